# @package _global_
# The actor starts as a behaviour clone of SGoLAM, the encoder and head from the same supervised
# pre-train (+ablation=pretrained plus the actor), and PPO fine-tunes all of it after 10 updates in
# which only the critic and the head learn. Why: by 2M PPO's policy maps 54-57% of the targets of
# an unseen episode where SGoLAM maps 85% (reports/target-hint-0.6M, "How the robots drive"); most
# failures are searches that run out of time. Cloning the explorer first, then reinforcing, is how
# PIRLNav (Ramrakhya et al. 2023) closed a like gap for ObjectNav. Make the file first, with the
# same preset and 16 envs (144k SGoLAM env steps with the default budget: they count toward the
# run's budget, so train 2M - 144k = 1,855,488 PPO steps):
#   mosab bench predictor preset=cpu world.num_envs=16 bench.predictor.actor_weight=1.0 \
#     bench.predictor.action_noise=0.3 bench.predictor.save=pretrained/bc.pt
arm: bc_init
model:
  init: pretrained/bc.pt
train:
  actor_warmup_updates: 10
