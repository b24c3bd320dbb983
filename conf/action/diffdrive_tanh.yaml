# @package model.action
name: diffdrive_tanh
log_std_init: 0.0
reverse: true     # false: forward only, linear command (v + 1) / 2 (+ablation=forward_only)
