# @package _global_
# Samples of prediction episodes do not send the prediction loss into the shared encoder.
defaults:
  - override /grad_stop: pred_episodes
arm: no_grad_flow
