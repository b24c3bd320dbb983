# @package _global_
# The policy and the head also read the target slot: per direction bin, how close a still-wanted
# target on the map comes along the coarse crop's free space (mosab/mapping/frontier.py), read off the
# crop alone. Why: with the target on the map its direction is in the observation, yet the in-PPO head
# missed it in a third or more of those samples (docs/experiments.md).
arm: target_hint
model:
  target_hint: true
  head:
    state_slots: [pred_history, pose_var, pred_circvar, collision, collision_recent, goal, target]
