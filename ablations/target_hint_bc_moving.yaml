# @package _global_
# +ablation=target_hint with the actor, encoder and head starting from a behaviour clone of SGoLAM
# that left out its commands slower than 0.1 of full speed (its opening scan and turns in place, which
# a clone repeats for ever); for 10 updates only the critic and the head learn, so the clone meets a
# trained critic. The clone is `mosab pretrain preset=cpu +ablation=target_hint pretrain.steps=9000
# pretrain.augment=none pretrain.out=<file>`; its 144,000 SGoLAM env steps are part of train.total_steps.
defaults:
  - target_hint
arm: target_hint_bc_moving
model:
  init: pretrained/bc_target_hint_moving.pt
train:
  actor_warmup_updates: 10
