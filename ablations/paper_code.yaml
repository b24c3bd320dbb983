# @package _global_
# The paper's public code where its habits differ from the paper's text
# (shared/docs/reference-code-notes.md): collision penalty -0.15, curriculum
# threshold 0.55 checked every 5 episodes, and the waypoint label at path node 6
# of a 0.1 m grid, about 0.6-0.85 m ahead instead of 0.4-0.55 m; and backward
# driving (its SB3 Gaussian on [-1, 1]).
arm: paper_code
model:
  action:
    reverse: true
task:
  reward_collision: -0.15
curriculum:
  threshold: 0.55
  every: 5
world:
  geodesic:
    label: grid
    waypoint_m: 0.7
