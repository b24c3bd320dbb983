# @package _global_
# In prediction episodes the policy's direction input is its predictions filtered in the world
# frame (time constant 1 s: each new prediction is turned from the heading it was made at into
# world bins and mixed in with weight 1 - exp(-0.1); the filter is turned into the current
# heading), not the last prediction alone. Why: in the shipped agent's failed unseen episodes the
# predictions' world direction over the last 400 steps is nearly uniform (circular variance 0.71,
# the label's 0.28): the guess turns with the robot, which follows it round the same room.
# A filtered guess that turns with the robot flattens instead, and the policy can tell.
arm: direction_filter
model:
  direction_filter_s: 1.0
