# @package model.head
# The paper's long-horizon prediction: 12-bin softmax over the next waypoint's direction.
name: waypoint_bins
weight: 0.1          # lambda of L_ppo + lambda * L_pred
temperature: 1.0     # softmax temperature of the distribution fed back (deployment: 0.1)
hidden: [256, 128]
mapped_weight: 1.0   # loss weight of the samples whose target is on the map (normalised): they are 13-15% of the samples, and the only ones where the label is in view
# state slots the head reads (mosab.task.state): not the direction input, and by default
# not prev_action, through which the head would decode the ground truth from the behaviour;
# target: the target slot (model.target_hint)
state_slots: [pred_history, pose_var, pred_circvar, collision, collision_recent, goal, target]
