# @package model.encoder
# A small fast CNN on both maps (2 CPU cores).
coarse: {name: small_cnn, channels: 32}
fine: {name: small_cnn, channels: 32}
