# @package _global_
# Map-only baseline: no prediction head, no direction input, no curriculum.
defaults:
  - override /head: none
  - override /curriculum: gt_only
arm: map_only
