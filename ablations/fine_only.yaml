# @package _global_
# Only the fine egocentric map.
arm: fine_only
model:
  encoder:
    coarse: null
