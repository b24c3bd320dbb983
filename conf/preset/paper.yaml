# @package _global_
# The paper's setting: ResNet-18 at 224 + NatureCNN at 84, 4.5M steps (a GPU preset: device=cuda).
defaults:
  - override /encoder: paper
obs:
  coarse_px: 224
  coarse_m: 14.784       # 224 px x 6.6 cm (the paper rounds to 14.8 m)
  fine_px: 84
  fine_m: 2.772          # 84 px x 3.3 cm
train:
  total_steps: 4500000
  rollout_steps: 2048
  minibatch: 64
  lr: 1.0e-4
pretrain:
  stride: 8              # 54,000 samples of 224 + 84 px crops (~9 GB) instead of 216,000
