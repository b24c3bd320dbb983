# @package model.encoder
# NatureCNN (32/64/64, kernels 8/4/3, strides 4/2/1) on both maps.
coarse: {name: nature_cnn}
fine: {name: nature_cnn}
