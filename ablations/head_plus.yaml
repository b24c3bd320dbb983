# @package _global_
# The prediction pipeline that `mosab bench predictor` picked, in PPO: the head
# has its own encoder (head_own_encoder), learns from each minibatch mirrored
# left-right too (head_mirror), and weighs the samples whose target is on the
# map 4x (model.head.mapped_weight).  On fixed SGoLAM data (supervised, 8 epochs)
# mirror + weight 4 lift top-1 on unseen apartments from 0.405 to 0.450 and with
# the target on the map from 0.53 to 0.73 (README, "What the instrument says").
arm: head_plus
model:
  head:
    encoder: own
    mapped_weight: 4.0
train:
  head_augment: mirror
