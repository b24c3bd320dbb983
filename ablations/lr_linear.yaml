# @package _global_
# The adopted arm (+ablation=target_hint_bc_moving) with the learning rate annealed linearly to 0 at
# train.total_steps (CleanRL's ppo_continuous_action.py does the same). Why: from 0.6M to 2M the
# adopted arm's periodic evaluations stay flat at ~0.5 under a constant 3e-4 (reports/learning); a
# step size that shrinks lets the late updates settle instead of wander. Its 2M run is
# train.total_steps=1851392 (with the clone's 144k env steps, 1,995,392). Measured at 2M, 2 seeds,
# against the same arm at a constant rate (reports/learning, session 28): unseen 74.2% against
# 60.0%, +14.2 pp [+5.0, +23.3]; the paper's protocol 82.9% against 67.1%, +15.8 pp [+6.7, +25.0].
defaults:
  - target_hint_bc_moving
arm: lr_linear
train:
  lr_schedule: linear
