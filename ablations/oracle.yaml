# @package _global_
# Ground-truth oracle (an upper bound): evaluated, not trained.
defaults:
  - override /agent: oracle
arm: oracle
