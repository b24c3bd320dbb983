# @package _global_
# Sized for 2 CPU cores (justified by `mosab bench train preset=cpu`): the same map
# extents at lower resolution (paper-size crops cost ~14x more per training sample
# on CPU), 4096 samples per update in minibatches of 512,
# from 64 envs x 64 steps: against 16 x 256 the same runs learnt faster per env step
# and trained ~1.25x faster (docs/experiments.md). Evaluations keep a
# 16-env batch: an episode's result does not depend on it, and on a 60-120-episode
# set a larger batch waits longer for its last episodes (README "Speed").
# Training episodes follow the CPU prototype that learned (shared/docs/prototype-notes.md):
# 1-3 targets, 1000-step limit, action std 0.37 at start and no entropy bonus.
# Evaluate on the paper's protocol with `mosab eval ... task.k_max=6 task.max_steps=3500`.
# The encoder is the small CNN on both crops and each update runs 2 PPO epochs (since
# 2026-12-20, 855a7ae): 78 GFLOP per update against NatureCNN's 433 with 4 epochs, ~1.8x the
# training throughput, and per env step it learns as well: paired over 2 seeds against
# NatureCNN x 4 epochs on one machine, unseen / the paper's protocol / seen, +9.2 / +10.4 /
# +4.2 pp at 2M, no interval clear of 0 (docs/experiments.md). The preset before:
# preset=cpu_nature.
# Training scenes: procedural apartments and the paper's 8 iGibson training plans, half the
# episodes each (the iGibson part left out with a warning where ../shared/scenes is missing,
# and in the test split, which shared/ does not hold). Against procedural alone at 0.6M PPO
# steps, 2 seeds, on 2 held-out plans: +11.7 pp [-8.3, +31.7] success, collision-limit
# endings 14% against 37%; on procedural test -8.3 pp [-20.0, +4.2] (docs/experiments.md).
defaults:
  - override /encoder: small
  - override /scenes: mix
scenes:
  parts:
    procedural: {weight: 0.5}
    igibson: {weight: 0.5}
obs:
  coarse_px: 64
  coarse_m: 14.784       # 7 cells per pixel (priority pooling keeps thin walls)
  fine_px: 48
  fine_m: 3.168          # 2 cells per pixel (2.77 m would need 4 reads per pixel)
world:
  num_envs: 64
task:
  k_max: 3
  max_steps: 1000
model:
  action:
    log_std_init: -1.0
    # The policy starts driving at 0.8 of full speed, not half: at 0.6M, 2 seeds, unseen
    # +20.0 pp [+7.5, +33.3] and the paper's protocol +22.9 pp [+10.0, +35.8] against
    # linear_init 0 (docs/experiments.md). Gaussian and tanh actions; discrete ignores it.
    linear_init: 0.6
train:
  rollout_steps: 64      # x 64 envs = 4096 samples per update
  minibatch: 512
  epochs: 2
  lr: 3.0e-4
  entropy: 0.0
  eval_every: 25
  eval_episodes_per_scene: 3
  checkpoint_every: 10
eval:
  num_envs: 16
