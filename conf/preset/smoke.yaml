# @package _global_
# Seconds-long runs for tests: tiny crops, few envs, short episodes.
world:
  num_envs: 4
obs:
  coarse_px: 32
  fine_px: 24
task:
  max_steps: 200
scenes:
  num_scenes: 4
