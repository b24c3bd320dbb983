# @package _global_
# The frontier slot of +ablation=frontier_hint measured along the map's free space: per direction
# bin, how close the nearest frontier is along an 8-connected path over the coarse crop's free,
# trace and door pixels that leaves the robot that way (mosab/mapping/frontier.py::frontier_path_closeness).
# Why: frontier_hint's straight-line slot was neutral at 0.6M and drove into more walls; the likely
# reason was that the closest frontier pixel often lies behind a wall, so its bin points at the
# wall. SGoLAM plans a path to its frontier instead; this slot names the way that path leaves.
arm: frontier_path
model:
  frontier_hint: true
  frontier_metric: path
