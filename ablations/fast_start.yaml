# @package _global_
# The policy starts driving at 0.8 of full speed instead of half: the initial mean
# of the linear action is 0.6 (forward-only: (0.6 + 1) / 2 = 0.8); PPO may learn
# any speed from there. At 0.6M steps `ours` drives its unseen episodes at 0.20 m/s
# (the shipped 2M agent at 0.24), SGoLAM at 0.32 m/s, and 71% of its failures run
# out of time while still moving: it covers less ground than the baseline it trails.
arm: fast_start
model:
  action:
    linear_init: 0.6
