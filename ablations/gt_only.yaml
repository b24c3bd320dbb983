# @package _global_
# No curriculum: the policy always observes the ground-truth direction, so it never learns to act
# on its own (imperfect) predictions, which is all it gets in evaluation.
defaults:
  - override /curriculum: gt_only
arm: gt_only
