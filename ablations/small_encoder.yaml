# @package _global_
# The small CNN on both crops (a 4x4 stride-4 patch conv, then a 3x3 stride-2 conv;
# ~1.0M + 0.4M multiply-adds per sample against NatureCNN's 3.4M + 1.5M): the same
# crops, a cheaper model (issue 13, docs/learning.md "small_encoder"). The CPU preset
# uses it since session 22, with 2 PPO epochs (conf/preset/cpu.yaml); on that preset this
# arm sets 4 epochs back, i.e. one change against the preset before it
# (preset=cpu_nature).
defaults:
  - override /encoder: small
train:
  epochs: 4
arm: small_encoder
