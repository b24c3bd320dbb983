# @package _global_
# The policy and the prediction head read, per direction bin, how close a still-wanted target on
# the map comes along the coarse crop's free space (the frontier slot's path metric with the
# target's pixels in place of the frontier: mosab/mapping/frontier.py::target_path_closeness).
# Why: with the target on the map its direction is in the observation (the mapped target's
# bearing agrees with the label in 0.88-0.90 of such samples), yet the in-PPO head gets 0.60-0.68
# of them right at 2M and a supervised one 0.53-0.80 (docs/learning.md), and 30% of the fast
# preset's failed unseen episodes at 2M end with a target on the map but not reached. Read off
# the crop alone, never the ground truth.
arm: target_hint
model:
  target_hint: true
  head:
    state_slots: [pred_history, pose_var, pred_circvar, collision, collision_recent, goal, target]
