# @package _global_
# Map-only baseline (the paper's): no prediction head, no direction input, no curriculum; plain
# end-to-end RL on the map, what the prediction head is measured against.
defaults:
  - override /head: none
  - override /curriculum: gt_only
arm: map_only
