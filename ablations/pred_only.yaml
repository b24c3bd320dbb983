# @package _global_
# No curriculum: the policy always observes its own prediction, so it never sees a reliable
# direction to learn to follow.
defaults:
  - override /curriculum: pred_only
arm: pred_only
