# @package _global_
# The prediction history in the state vector is turned into the current heading (each of the
# last 16 predictions from the heading it was made at), and its circular variance is taken in
# the world frame; the paper's history keeps each prediction in the frame of its own step.
# Why: the head reads this history, and in the shipped agent's failures its guess turns with
# the robot (world circular variance 0.71 over the last 400 steps, the label's 0.28). In the
# frame it was made in, a past guess says nothing about where it points now, so the head
# cannot hold a guess still; turned, the history is a world-consistent memory it can keep.
# (+ablation=direction_filter steadied the policy's input instead and lost; reports/direction-filter-0.6M.)
arm: history_heading
model:
  history_frame: heading
