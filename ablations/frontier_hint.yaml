# @package _global_
# The policy also reads where the map's frontier lies: per direction bin, how close the closest
# unexplored pixel beside free space comes in the coarse crop (exp(-d / 3 m); mosab/mapping/frontier.py),
# appended to the state vector. The head's inputs are unchanged.
# Why: the learned agent loses at search, not at the last metres (with the true direction it succeeds
# in 95-100% of unseen episodes; with its own it loops through rooms it has mapped, and it had 64% of
# the targets on its map against SGoLAM's 85%). A frontier explorer plans towards exactly this; the
# policy otherwise has to find it in the crop's pixels from PPO's reward alone.
arm: frontier_hint
model:
  frontier_hint: true
