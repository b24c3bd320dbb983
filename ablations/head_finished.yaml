# @package _global_
# The prediction head learns only from samples whose episode has ended. Today each
# update trains it on the labels of the episodes still running, and their next steps
# use it: training episodes see a predictor adapted to their own apartment, which no
# evaluation sees (`mosab bench adaptation`: prediction episodes 0.29 / 0.36 frozen
# against 0.45 / 0.44 live at the CPU preset). Samples wait in a window of rollouts
# (mosab/train/finished.py) and then enter a head replay of 32,768 samples (8 CPU-preset
# rollouts), from which every minibatch step trains the head. Costs one more encoder
# forward and backward per minibatch (the update takes ~2x as long), and ~1.2 GB of
# crops at the CPU preset (~30,000 samples waiting, 32,768 in the replay).
arm: head_finished
train:
  head_replay: 32768
  head_labels: finished
