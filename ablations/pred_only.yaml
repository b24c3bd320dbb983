# @package _global_
# No curriculum: the policy always observes its own prediction.
defaults:
  - override /curriculum: pred_only
arm: pred_only
