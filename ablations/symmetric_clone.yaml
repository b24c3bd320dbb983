# @package _global_
# +ablation=head_symmetries starting from a clone trained like its head: on 3x the SGoLAM data, each
# sample also in the square's 8 symmetries. Why: that clone's head scores 0.535 on unseen apartments
# against the default clone's 0.43 (docs/experiments.md). The clone is the pretrain section's default
# recipe, made by `mosab pretrain preset=cpu +ablation=target_hint pretrain.out=<file>`
# (model.init=pretrain makes it for the run's own config and seed). Its 432,000 SGoLAM env steps are
# part of train.total_steps: a 2M run is train.total_steps=1996672, 382 PPO updates of 4096 samples.
defaults:
  - head_symmetries
arm: symmetric_clone
model:
  init: pretrained/bc_target_hint_moving_sym.pt
