# @package model.action
name: diffdrive_tanh
log_std_init: 0.0
