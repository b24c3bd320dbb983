# @package _global_
# The small CNN on both crops (a 4x4 stride-4 patch conv, then a 3x3 stride-2 conv;
# ~1.0M + 0.4M multiply-adds per sample against NatureCNN's 3.4M + 1.5M): the same
# crops, a cheaper model. One change against the CPU preset's NatureCNNs, for
# issue 13 (training throughput): it becomes the default only if it learns as well
# per env step (docs/learning.md, "small_encoder").
defaults:
  - override /encoder: small
arm: small_encoder
