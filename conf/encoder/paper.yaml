# @package model.encoder
# The paper: ResNet-18 on the coarse map (-> 256), NatureCNN on the fine map (-> 128).
coarse: {name: resnet18, weights: null, imagenet_norm: true}   # weights: a local torchvision state dict
fine: {name: nature_cnn}
