# @package _global_
# Only the fine egocentric map (no coarse crop): what the coarse crop's range adds.
arm: fine_only
model:
  encoder:
    coarse: null
