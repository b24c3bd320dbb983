# @package _global_
# A constant learning rate instead of the linear anneal to 0 at train.total_steps: at 2M the anneal
# gave +14.2 pp [+5.0, +23.3] unseen and +15.8 pp [+6.7, +25.0] on the paper's protocol (docs/experiments.md).
arm: lr_constant
train:
  lr_schedule: constant
