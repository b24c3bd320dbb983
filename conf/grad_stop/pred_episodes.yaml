# @package grad_stop
# The no_grad_flow ablation: samples of prediction episodes do not send the prediction loss into the encoder.
name: pred_episodes
