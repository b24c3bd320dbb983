# @package _global_
# The paper's ResNet-18 on the coarse map, with the preset's other settings (the CPU preset's
# encoder is the small CNN): what the paper's larger encoder gives at the same budget.
arm: resnet18_coarse
model:
  encoder:
    coarse: {name: resnet18, weights: null, imagenet_norm: true}
