# @package _global_
# The prediction head also learns from every minibatch mirrored left-right
# (crops flipped, bins k -> -k, the angular action negated): twice the
# apartments for the head, which otherwise memorises its training apartments
# (bench predictor: 0.93 top-1 on its training samples, 0.43 on unseen ones).
# Valid because the sight label mirrors with the scene.  Costs one more encoder
# forward and backward per minibatch.
arm: head_mirror
train:
  head_augment: mirror
