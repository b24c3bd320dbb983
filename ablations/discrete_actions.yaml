# @package _global_
# Discrete actions (forward / left / right / backward) instead of continuous velocities, as in
# most earlier multi-object search work; whether the continuous action space costs the learner.
defaults:
  - override /action: discrete
arm: discrete_actions
