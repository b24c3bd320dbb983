# @package _global_
# The method from the committed clone pretrained/bc_target_hint_moving_sym.pt (the pre-training stage's
# default recipe on the CPU preset's crops, seed 0, made on 2026-12-21 at 9c9c24a) instead of one made
# for the run: it skips the stage's rollouts and training (about half an hour on 2 cores). Its 432,000
# SGoLAM env steps still count toward train.total_steps. Only for presets with the CPU preset's crops.
arm: committed_clone
model:
  init: pretrained/bc_target_hint_moving_sym.pt
