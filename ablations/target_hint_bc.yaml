# @package _global_
# +ablation=target_hint with the actor, encoder and head starting from a behaviour clone of SGoLAM
# (+ablation=bc_init's settings): the clone's model must match, so make its file with the slot on:
#   mosab bench predictor preset=cpu world.num_envs=16 +ablation=target_hint \
#     bench.predictor.actor_weight=1.0 bench.predictor.action_noise=0.3 bench.predictor.save=pretrained/bc_target_hint.pt
defaults:
  - target_hint
arm: target_hint_bc
model:
  init: pretrained/bc_target_hint.pt
train:
  actor_warmup_updates: 10
