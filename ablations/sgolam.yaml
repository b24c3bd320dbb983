# @package _global_
# SGoLAM baseline (frontier exploration + planner, no learning): evaluated, not trained; the
# strong non-learned reference.
defaults:
  - override /agent: sgolam
arm: sgolam
