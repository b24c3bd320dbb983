# @package _global_
# The head learns in PPO from the minibatch alone, not also from a copy in another of the square's 8
# symmetries (the clone still does). With them the in-PPO head held 0.500 top-1 against 0.481, at one
# more encoder pass per minibatch (docs/experiments.md, `head_symmetries`).
arm: no_head_symmetries
train:
  head_augment: none
