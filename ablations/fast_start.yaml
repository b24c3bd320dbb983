# @package _global_
# The policy starts driving at 0.8 of full speed instead of half: the initial mean
# of the linear action is 0.6 (forward-only: (0.6 + 1) / 2 = 0.8); PPO may learn
# any speed from there. At 0.6M steps `ours` drives its unseen episodes at 0.20 m/s
# (the shipped 2M agent at 0.24), SGoLAM at 0.32 m/s, and 71% of its failures run
# out of time while still moving: it covers less ground than the baseline it trails.
# At 0.6M (seeds 0 / 1, reports/fast-start-0.6M): unseen 40.8% against 20.8%
# (+20.0 pp [+7.5, +33.3]), the paper's protocol 46.2% against 23.3% (+22.9 pp
# [+10.0, +35.8]), 0.34 m/s against 0.21. The CPU preset now starts this way;
# this file names the change for the other presets and for the record.
arm: fast_start
model:
  action:
    linear_init: 0.6
