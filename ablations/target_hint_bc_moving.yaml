# @package _global_
# +ablation=target_hint_bc starting from the committed clone of SGoLAM's *moving* commands: the actor's
# loss left out the commands slower than 0.1 of full speed (its opening scan, its turns in place),
# which a clone repeats for ever (reports/target-hint-bc-moving-0.6M). The file was made with
#   mosab bench predictor preset=cpu world.num_envs=16 train.threads=1 +ablation=target_hint \
#     bench.predictor.actor_weight=1.0 bench.predictor.action_noise=0.3 bench.predictor.actor_min_linear=0.1 \
#     bench.predictor.save=pretrained/bc_target_hint_moving.pt
# It saw 144k SGoLAM env steps: train 144k fewer (train.total_steps=471040 against 614400) for a fair match.
defaults:
  - target_hint_bc
arm: target_hint_bc_moving
model:
  init: pretrained/bc_target_hint_moving.pt
