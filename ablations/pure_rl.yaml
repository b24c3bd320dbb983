# @package _global_
# The paper's pure-RL recipe: no cloned start (no pre-training stage, the whole budget is PPO) and so
# no actor warm-up. From a clone the method gained +9.2 pp unseen and +21.7 pp on the paper's protocol
# at 0.6M, +10.0 pp unseen at 2M (docs/experiments.md, `target_hint_bc_moving`).
arm: pure_rl
model:
  init: null
train:
  actor_warmup_updates: 0
