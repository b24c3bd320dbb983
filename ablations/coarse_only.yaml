# @package _global_
# Only the coarse egocentric map.
arm: coarse_only
model:
  encoder:
    fine: null
