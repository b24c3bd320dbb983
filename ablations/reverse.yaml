# @package _global_
# The robot may drive backward: the linear command is the clipped policy action
# in [-1, 1], as the paper's code allowed. This was the default until the
# learning study (reports/learning-early) measured forward-only driving against it:
# at 0.6M steps, 20.0 / 20.0% unseen success (seeds 0 / 1) against 5.0 / 6.7%,
# stuck 12 / 7% of the episodes against 63 / 48%. Runs trained before then
# (their configs have no model.action.reverse) keep this behaviour.
arm: reverse
model:
  action:
    reverse: true
