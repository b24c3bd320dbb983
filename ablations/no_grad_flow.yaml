# @package _global_
# The paper's gradient-flow ablation: samples of prediction episodes do not send the prediction
# loss into the shared encoder; whether the head's loss shaping the encoder matters.
defaults:
  - override /grad_stop: pred_episodes
arm: no_grad_flow
