# @package _global_
# SGoLAM baseline (frontier exploration + planner): evaluated, not trained.
defaults:
  - override /agent: sgolam
arm: sgolam
