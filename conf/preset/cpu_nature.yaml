# @package _global_
# The CPU preset before 2026-12-20 (855a7ae): NatureCNN on both crops and 4 PPO epochs per
# update (the paper's epochs), 433 GFLOP per update against the small CNN x 2 epochs' 78.
# Every CPU-preset run before then trained this way (its run folder records it).
defaults:
  - cpu
  - override /encoder: nature
train:
  epochs: 4
