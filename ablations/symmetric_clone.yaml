# @package _global_
# +ablation=head_symmetries starting from a clone trained the same way as its head: on 3x the SGoLAM
# data (budget=large) with each sample also seen in the square's 8 symmetries. Why: the default clone's
# head scores 0.43 on the instrument's unseen apartments and PPO's head ends at 0.48 at 2M, where
# this clone scores 0.535 (0.578 read out over the symmetries); PPO's head starts from it. The file was made with
#   mosab bench predictor preset=cpu world.num_envs=16 train.threads=2 +ablation=target_hint \
#     bench.predictor.actor_weight=1.0 bench.predictor.action_noise=0.3 bench.predictor.actor_min_linear=0.1 \
#     bench.predictor.augment=mirror_rot90 bench.predictor.budget=large \
#     bench.predictor.save=pretrained/bc_target_hint_moving_sym.pt
# It saw 432k SGoLAM env steps: its 2M run is train.total_steps=1564672 (1,996,672 with them).
defaults:
  - head_symmetries
arm: symmetric_clone
model:
  init: pretrained/bc_target_hint_moving_sym.pt
