# @package _global_
# The paper's study on 2 CPU cores: every learned arm trained with the
# CPU preset to the paper's 4.5M env steps, pre-training included (one thread per job, two jobs side by side), then
# every arm evaluated on the paper's protocol: k = 1-6, at most 3,500 steps, 75
# episodes per scene, deterministic, prediction-only, the same episodes for every
# arm; seen = the 8 iGibson training floor plans, unseen = 8 procedural test
# apartments. The command (README, "Studies and reports"):
#   mosab -m +ablation=ours,map_only,goal_prediction,no_grad_flow,sgolam,oracle,random \
#     seed=0,1 preset=paper_study hydra/launcher=parallel
# A job stopped on the way continues with `mosab resume <its run folder>`.
defaults:
  - cpu
train:
  total_steps: 4500000   # the paper's budget per seed, pre-training included (PPO gets the rest)
  threads: 1
eval:
  splits: {seen: "igibson:train", unseen: "procedural:test"}
  task: {k_max: 6, max_steps: 3500}
  episodes_per_scene: 75
  num_scenes: 8
  # 600 episodes a block: 64 envs at once cost less per step than 16 (1.11x on 200
  # episodes, README "Speed") and the tail of the longest episodes is short beside it.
  # Learned agents give the same episodes at any batch size; SGoLAM, the oracle and
  # random draw their random actions from one stream for the batch.
  num_envs: 64
report:
  name: paper-study
  note: "The paper's study on 2 CPU cores: CPU preset: every learned arm cloned from SGoLAM by its pre-training stage, then PPO, on procedural apartments and the 8 iGibson training plans, 4.5M env steps per run with the pre-training; the paper's protocol (k = 1-6, 3,500 steps, 75 episodes per scene) on the 8 iGibson training plans (seen) and 8 procedural test apartments (unseen)."
