# @package _global_
# The prediction head gets a map encoder of its own (the same architecture),
# trained by the prediction loss alone; the policy and the critic keep theirs.
# In the shared encoder the value and policy losses erode what the head needs:
# the in-PPO head stays near 0.30 top-1 while a supervised one reaches 0.43 on
# unseen apartments, and a pre-trained head falls from 0.42 to 0.31 within
# 0.2M steps (reports/learning-early).  Costs one more encoder pass per step.
arm: head_own_encoder
model:
  head:
    encoder: own
