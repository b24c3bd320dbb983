# @package _global_
# The earlier waypoint label: the point 0.5 m along the 8-connected grid walk of the shortest path.
# Among tied shortest paths the walk's 45-degree steps depend on the world frame, which a heading-up
# crop does not show, so the label is not a function of the observation (the default `sight` label
# rotates with the scene).
arm: grid_label
world:
  geodesic:
    label: grid
