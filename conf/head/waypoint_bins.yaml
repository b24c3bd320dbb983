# @package model.head
# The paper's long-horizon prediction: 12-bin softmax over the next waypoint's direction.
name: waypoint_bins
weight: 0.1          # lambda of L_ppo + lambda * L_pred
temperature: 1.0     # softmax temperature of the distribution fed back (deployment: 0.1)
hidden: [256, 128]
