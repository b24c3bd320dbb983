# @package _global_
# The prediction head also learns, in every minibatch step, from as many samples
# drawn from the last 32,768 of earlier rollouts (8 rollouts at the CPU preset;
# about 0.6 GB of crops). Today each sample trains the head 4 times and is then
# dropped, and the in-PPO head scores 11 pp below the same network trained offline
# (bench predictor C vs A); the label does not depend on the policy, so old
# (observation, label) pairs stay valid. Costs one more encoder forward and
# backward per minibatch. The buffer is not checkpointed: a resumed run refills it.
arm: head_replay
train:
  head_replay: 32768
