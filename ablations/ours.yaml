# @package _global_
# The method (the base config), as a named arm for sweeps and the reference every other arm is
# compared with: `mosab -m +ablation=ours,map_only,sgolam seed=0,1`. It starts from a clone of
# SGoLAM made by the pre-training stage (model.init=pretrain), reads the target slot, trains its
# head on the square's 8 symmetries and anneals the learning rate (docs/experiments.md).
arm: ours
