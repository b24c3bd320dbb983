# @package _global_
# +ablation=head_symmetries starting from a clone trained like its head: on 3x the SGoLAM data, each
# sample also in the square's 8 symmetries. Why: that clone's head scores 0.535 on unseen apartments
# against the default clone's 0.43 (docs/experiments.md). Its 432k SGoLAM env steps count toward the
# budget: a 2M run is train.total_steps=1564672.
defaults:
  - head_symmetries
arm: symmetric_clone
model:
  init: pretrained/bc_target_hint_moving_sym.pt
