# @package _global_
# +ablation=frontier_path, and the prediction head reads the frontier slot too (the policy already
# does). Why: with the target not yet on the map the label is the way to where the target lies
# beyond the explored space, and the shortest path there leaves through a frontier; the path-measured
# slot is a non-local reading of the crop that a small CNN does not compute on its own.
# The slot is computed from the coarse crop alone, never from the ground truth.
defaults:
  - frontier_path
arm: frontier_path_head
model:
  head:
    state_slots: [pred_history, pose_var, pred_circvar, collision, collision_recent, goal, frontier]
