# @package _global_
# Discrete actions (forward / left / right / backward) instead of continuous velocities.
defaults:
  - override /action: discrete
arm: discrete_actions
