# @package model.head
# The goal-prediction baseline: angle (cos, sin; 1 - cos loss) and log distance (L1) of the closest target.
name: goal_polar
weight: 0.1
temperature: 1.0
hidden: [256, 128]
kappa: 4.0           # concentration of the bin distribution made from the predicted angle
# state slots the head reads (mosab.task.state): not the direction input, and by default
# not prev_action, through which the head would decode the ground truth from the behaviour;
# target: the target slot (model.target_hint)
state_slots: [pred_history, pose_var, pred_circvar, collision, collision_recent, goal, target]
