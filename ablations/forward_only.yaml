# @package _global_
# Today's default, named for the learning study's arm (reports/learning-early), where it
# was one change against the earlier default (+ablation=reverse).
# The robot drives forward only: the linear command is (v + 1) / 2 of the clipped
# policy action, so the policy's neutral output is half speed ahead. Prediction-only
# evaluations of `ours` at 2M steps end stuck in 62-63% of unseen episodes, mostly in
# open space at the edge of the known map: the deterministic policy dithers forward
# and backward (mean v -0.01, |v| 0.17, |w| 0.05 over the stalled steps of 16 unseen rollouts)
# where its prediction is unsure. Backward driving, which the camera cannot see,
# gives the policy a way to stand still by averaging forward and back.
arm: forward_only
model:
  action:
    reverse: false
