# @package _global_
# Only the coarse egocentric map (no fine crop): what the fine crop's detail adds.
arm: coarse_only
model:
  encoder:
    fine: null
