# @package _global_
# The encoder and head start from a supervised pre-train on SGoLAM rollouts (the
# paper's ResNet started from ImageNet weights).  Make the file first, with the
# same preset:  mosab bench predictor preset=cpu bench.predictor.save=pretrained/cpu.pt
# Its rollouts (train_env_steps in the benchmark's JSON: 144k with the default
# budget) count toward a run's env-step budget.
arm: pretrained
model:
  init: pretrained/cpu.pt
