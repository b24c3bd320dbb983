# Evaluation protocol (mosab eval); filled in with the baselines issue.
episodes_per_scene: 75   # the paper: 75, k spread evenly over k_min..k_max
k: null                  # an int: every episode has exactly k targets
seed: 1000               # seeds the fixed episode sets (independent of `seed`)
