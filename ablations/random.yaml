# @package _global_
# Uniform random actions (a lower bound): evaluated, not trained.
defaults:
  - override /agent: random
arm: random
