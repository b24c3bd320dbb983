# @package _global_
# The paper's method (the base config), as a named arm for sweeps and the reference every
# other arm is compared with: `mosab -m +ablation=ours,map_only,sgolam seed=0,1`.
arm: ours
