# @package model.action
# forward / left / right / backward at fixed velocities (fractions of the maxima), 10 Hz.
name: discrete
linear: 1.0
angular: 1.0
