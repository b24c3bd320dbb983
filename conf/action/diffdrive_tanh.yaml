# @package model.action
name: diffdrive_tanh
log_std_init: 0.0
reverse: false    # forward only: the linear command is (v + 1) / 2 (docs/experiments.md); true: the paper's [-1, 1] (+ablation=reverse)
linear_init: 0.0  # the initial mean of the linear action: forward-only, 0 starts at half speed (the CPU preset: 0.6)
