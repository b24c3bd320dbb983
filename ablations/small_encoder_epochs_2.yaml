# @package _global_
# The small CNN on both crops (+ablation=small_encoder) and 2 PPO epochs per update instead of
# 4: the CPU preset since session 22 (conf/preset/cpu.yaml), so on that preset this arm only
# renames the default. It keeps its name for the session-21 runs (reports/cpu-probes-0.6M,
# reports/fast-cpu-1M, reports/fast-vs-default-2M) and carries the two changes to other presets.
defaults:
  - override /encoder: small
train:
  epochs: 2
arm: small_encoder_epochs_2
