# @package _global_
# The paper's ResNet-18 on the coarse map (with the CPU preset's other settings).
arm: resnet18_coarse
model:
  encoder:
    coarse: {name: resnet18, weights: null, imagenet_norm: true}
