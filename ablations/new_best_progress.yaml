# @package _global_
# The distance reward pays only for getting closer to the closest remaining target than
# ever before on this leg (since the start or the last find); moving away costs nothing
# beyond the time penalty. The paper's reward (task.reward_distance=signed) also
# penalises every step away. Under it, `ours` trained to 2M steps stops in open space
# (linear command 0) wherever its prediction is unsure (peak ~0.34): 34% of the steps of
# 16 unseen rollouts and 43% of the unseen evaluation episodes of seed 0 end stuck,
# against 1.5% and 15% at 0.6M. Following an unsure prediction risks a penalty that
# standing still does not.
arm: new_best_progress
task:
  reward_distance: new_best
