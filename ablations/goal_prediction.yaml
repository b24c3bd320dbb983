# @package _global_
# Goal-prediction baseline: predict the closest target's angle and distance instead of the
# waypoint direction; the direction input shows the closest target's bearing.
defaults:
  - override /head: goal_polar
arm: goal_prediction
task:
  direction_label: goal
