# @package _global_
# +ablation=target_hint_bc_moving with the learning rate annealed linearly to 0 at train.total_steps,
# as CleanRL does. Why: under a constant rate that arm's periodic evaluations stayed flat from 0.6M to
# 2M steps; a shrinking step lets the late updates settle (+14.2 pp unseen at 2M, docs/experiments.md).
defaults:
  - target_hint_bc_moving
arm: lr_linear
train:
  lr_schedule: linear
