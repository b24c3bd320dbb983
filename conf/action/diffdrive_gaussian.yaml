# @package model.action
# The paper: diagonal Gaussian on (v, w), clipped to [-1, 1] by the env.
name: diffdrive_gaussian
log_std_init: 0.0
reverse: true     # false: forward only, linear command (v + 1) / 2 (+ablation=forward_only)
