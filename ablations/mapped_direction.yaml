# @package _global_
# Prediction episodes: once a wanted target is on the map, the policy's direction input is
# that target's bearing (a perfect detector of target colours on its own map), the head's
# prediction before that. On the instrument's SGoLAM data the mapped target's bearing
# agrees with the label in 0.875 of the samples where the target is on the map, the
# supervised head in 0.55 (docs/learning.md, "Why the predictor fails"). The head keeps
# learning the label, so the prediction still guides the search before the target is seen.
arm: mapped_direction
model:
  mapped_direction: true
