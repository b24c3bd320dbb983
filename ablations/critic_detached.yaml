# @package _global_
# The critic reads the shared map features detached: the value loss no longer
# trains the encoder, which then learns from the actor's objective and the
# prediction loss alone.  At init the value loss's gradient in the encoder was
# 30-65x that of 0.1 x the prediction loss (shared/diagnostics/label-audit/gradnorms.py).
arm: critic_detached
model:
  critic_map_grad: false
