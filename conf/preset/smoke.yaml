# @package _global_
# Seconds-long runs for tests: tiny crops and networks, few envs, short episodes.
defaults:
  - override /encoder: small
world:
  num_envs: 4
obs:
  coarse_px: 32
  fine_px: 24
task:
  max_steps: 200
scenes:
  num_scenes: 4
train:
  total_steps: 704       # 192 of pre-training (below) + 4 PPO updates of 128
  rollout_steps: 32
  minibatch: 64
  epochs: 2
  eval_every: 2
  eval_episodes_per_scene: 1
  eval_scenes: 2
  checkpoint_every: 2
  bf16: false
  threads: 1             # tests run one pytest-xdist worker per core
eval:
  num_scenes: 2
  episodes_per_scene: 2
pretrain:                # a seconds-long clone: 4 teacher envs x 48 steps, one epoch
  num_envs: 4
  steps: 48
  epochs: 1
