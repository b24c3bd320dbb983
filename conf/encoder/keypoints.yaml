# @package model.encoder
# NatureCNN on both maps, each with 8 spatial-softmax keypoints of its first conv
# (positions in the heading-up crop are bearings; mosab/agents/encoders.py).
coarse: {name: nature_keypoints, keypoints: 8}
fine: {name: nature_keypoints, keypoints: 8}
