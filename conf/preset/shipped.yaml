# @package _global_
# `make run`: the quickstart of the shipped agents (checkpoints/): the learned arms
# evaluate checkpoints/<arm>.pt instead of training, beside the baselines, on 60
# unseen procedural episodes with k = 1-6 and the paper's 3,500-step limit, and
# the report goes to reports/quickstart/. Each card (checkpoints/<arm>.md) gives
# the command that trained the agent.
defaults:
  - quickstart
shipped: true
eval:
  splits: {seen: null, unseen: test}   # null: the seen block is left out
  task: {k_max: 6, max_steps: 3500}
report:
  name: quickstart
  note: "Quickstart of the shipped agents (checkpoints/, CPU preset; each card gives its training command and budget), evaluated with the baselines on 60 unseen procedural episodes, k = 1-6, at most 3,500 steps."
