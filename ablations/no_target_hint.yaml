# @package _global_
# Without the target slot: neither the policy nor the head reads how close a mapped target comes along
# the crop's free space. The slot was adopted for a head that missed mapped targets in a third of those
# samples and PPO runs that ended beside a target they had mapped (docs/experiments.md, `target_hint`).
arm: no_target_hint
model:
  target_hint: false
  head:
    state_slots: [pred_history, pose_var, pred_circvar, collision, collision_recent, goal]
