# @package _global_
# No curriculum: the policy always observes the ground-truth direction.
defaults:
  - override /curriculum: gt_only
arm: gt_only
