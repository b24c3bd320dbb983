# @package _global_
# The adopted arm (+ablation=target_hint_bc_moving) with an asymmetric critic: the value function also
# reads the task's ground truth (SearchTask.privileged: the label's bin, the geodesic distance to the
# closest remaining target, whether it is on the map, the targets left, the episode kind), which the
# actor and the head never see. Why: where the target is not yet on the map, the return (finds and
# the geodesic-progress reward) depends on where the target is, which a critic reading the partial
# map can only guess; a critic that knows it gives the actor advantages with less noise (Pinto et
# al., 2018, asymmetric actor-critic). Evaluation does not change: only the actor acts.
defaults:
  - target_hint_bc_moving
arm: privileged_critic
model:
  critic_privileged: true
