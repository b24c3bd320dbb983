# @package _global_
# The prediction head also reads the previous action.  In ground-truth episodes
# that action is the policy's answer to the ground-truth direction, so the head
# can decode the label from the behaviour instead of the map (see the README).
arm: head_prev_action
model:
  head:
    state_slots: [pred_history, pose_var, pred_circvar, collision, collision_recent, prev_action, goal]
