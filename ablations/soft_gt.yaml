# @package _global_
# The ground-truth direction input as a soft distribution, softmax(3 cos(bin - angle))
# (peak ~0.34), like the predictions the policy is given in prediction episodes
# (peak ~0.3), instead of a one-hot it never sees there.  The paper's code fed a soft
# ground truth.
arm: soft_gt
task:
  gt_kappa: 3.0
