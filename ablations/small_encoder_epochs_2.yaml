# @package _global_
# The CPU preset made ~2x faster to train (issue 13): the small CNN on both crops
# (+ablation=small_encoder) and 2 PPO epochs per update instead of 4. The update's
# arithmetic falls from 433 to 78 GFLOP per 4,096 samples; `mosab bench train
# preset=cpu +ablation=small_encoder_epochs_2` ran 2,834 env-steps/s against the
# default's 1,199-1,594 in one sitting (session 21, AMD EPYC Zen 5). Per env step it
# learns within two seeds' noise of the default at 0.6M, 1M and 2M, but leans worse
# on the paper's protocol at 1M and 2M (-7.9 / -10.0 pp; reports/fast-cpu-1M,
# reports/fast-cpu-2M, docs/learning.md session 21): a quick-probe preset, not the default.
defaults:
  - override /encoder: small
train:
  epochs: 2
arm: small_encoder_epochs_2
