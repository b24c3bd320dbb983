# @package _global_
# `make run`: a short real study on 2 cores in <= 15 minutes: the CPU preset's
# model trained briefly (two arms side by side, one thread each), evaluated with
# the baselines on 60 seen and 60 unseen procedural episodes, and its report in
# reports/quickstart/.  The training budget is far below the paper's 4.5M steps:
# the report says so.
defaults:
  - cpu
train:
  total_steps: 195840    # 32,000 of pre-training (below) + 40 PPO updates of 4096 samples
  threads: 1
  eval_every: 10
  eval_scenes: 8
  eval_episodes_per_scene: 2
  checkpoint_every: 10
  progress: true
eval:
  num_scenes: 20
  episodes_per_scene: 3
  figures: 4
report:
  name: quickstart
  note: "Quickstart study: 164k training steps per learned arm on 2 CPU cores (the paper trains 4.5M), one seed; a smoke test of the pipeline, not the paper's numbers."
pretrain:
  steps: 2000           # x 16 teacher envs: a short clone (the method's is 27,000)
