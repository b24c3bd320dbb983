# @package _global_
# Discrete actions (forward / left / right / backward) instead of continuous velocities, as in
# most earlier multi-object search work; whether the continuous action space costs the learner. A
# discrete actor has no command to clone: its pre-training starts the encoder and head only.
defaults:
  - override /action: discrete
arm: discrete_actions
pretrain:
  actor_weight: 0.0
