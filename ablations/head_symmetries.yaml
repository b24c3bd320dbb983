# @package _global_
# +ablation=lr_linear with the head also learning from a copy of each minibatch in another of the
# square's 8 symmetries (mirrored and / or quarter-turned, the label moving with it: mosab/agents/mirror.py).
# Why: on fixed SGoLAM data a head trained so scored 0.497 on unseen apartments against 0.445 and
# memorised less (docs/experiments.md). Costs one more encoder pass per minibatch.
defaults:
  - lr_linear
arm: head_symmetries
train:
  head_augment: mirror_rot90
