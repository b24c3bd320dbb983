# @package _global_
# The adopted arm with the learning rate annealed (+ablation=lr_linear), its prediction head also
# learning from a copy of each minibatch in another of the square's 8 symmetries (mirrored and / or
# turned by quarter turns, the label's bin moving with it: mosab/agents/mirror.py). Why: on the
# instrument's fixed SGoLAM data a supervised head trained so scores 0.497 on unseen apartments
# against 0.445 without (0.444 against 0.391 with the target not on the map) and memorises less
# (0.67 on its own samples against 0.96; `mosab bench predictor ... bench.predictor.augment=mirror_rot90`,
# reports/predictor-target-hint). Costs one more encoder forward and backward per minibatch.
defaults:
  - lr_linear
arm: head_symmetries
train:
  head_augment: mirror_rot90
