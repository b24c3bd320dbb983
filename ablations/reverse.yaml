# @package _global_
# The robot may also drive backward: the linear command is the clipped policy action in [-1, 1],
# as the paper's code allowed (the default drives forward only). Backward driving, which the camera
# cannot see, lets the policy stand still by averaging forward and back; it measured far worse
# (docs/experiments.md). Runs whose configs have no model.action.reverse drove this way.
arm: reverse
model:
  action:
    reverse: true
