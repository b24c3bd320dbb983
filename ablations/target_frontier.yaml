# @package _global_
# +ablation=target_hint plus the path-measured frontier slot (+ablation=frontier_path): the two
# things SGoLAM plans along, the way to a wanted target the map shows and, before there is one,
# the way to the nearest frontier. The policy reads both, the head the target slot only (the
# frontier slot gave the head +0.8 pp on the instrument, docs/learning.md, session 22).
defaults:
  - target_hint
arm: target_frontier
model:
  frontier_hint: true
  frontier_metric: path
