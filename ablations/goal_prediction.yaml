# @package _global_
# Goal-prediction baseline (the paper's): the head predicts the closest target's angle and distance
# instead of the waypoint direction, and the direction input shows that target's bearing; whether
# the long-horizon waypoint label is what helps.
defaults:
  - override /head: goal_polar
arm: goal_prediction
task:
  direction_label: goal
