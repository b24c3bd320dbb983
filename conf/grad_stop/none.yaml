# @package grad_stop
# The paper: prediction-loss gradients reach the shared encoder from every episode.
name: none
