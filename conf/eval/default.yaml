# Evaluation protocol (mosab eval agent=<name> | checkpoint=<run>).
episodes_per_scene: 75   # the paper: 75, k spread evenly over k_min..k_max
k: null                  # an int: every episode has exactly k targets
seed: 1000               # seeds the fixed episode sets (independent of `seed`)
num_envs: null           # envs stepped together; null = world.num_envs
# A run folder's checkpoint: latest, or best (the one the periodic evaluation scored highest;
# on the CPU preset its 24 episodes cannot tell checkpoints apart, and over 8 runs best.pt
# scored 21.5% unseen against the latest's 27.1%: see docs/experiments.md)
pick: latest
stochastic: false        # learned agents: sample actions instead of the mean
bf16: auto               # learned agents: auto = the checkpoint's train.bf16 where the hardware computes bf16, float32 elsewhere | true | false
ground_truth_direction: false  # learned agents: a diagnostic, not the protocol: show the policy the true direction (a perfect predictor)
# Deployment knobs of the paper's real-robot test (action_scale 0.55, inflate_m
# 0.05, temperature 0.1).  Simulation evaluation keeps them neutral:
action_scale: 1.0        # every agent's actions are multiplied by this
inflate_m: 0.0           # learned agents: obstacles in the map they see inflated by this
temperature: 1.0         # learned agents: softmax temperature of the waypoint prediction
figures: 0               # N: final-map PNGs of N episodes spread over the set -> <run>/figures/
video: false             # with figures: also an mp4 of each of those episodes
num_scenes: null         # the first N scenes of the split (null: all of them)
# episodes.csv `outcome`: a step-limit end is `stuck` (not `timeout_moving`) when
# the robot got less than stuck_m (straight line) over the episode's last stuck_window_s
stuck_window_s: 10.0     # seconds (100 steps at 10 Hz); > 0
stuck_m: 0.3             # metres; > 0
# A study arm (`mosab train`, and `mosab train agent=<name>` for a baseline arm)
# evaluates its best checkpoint after training on each split below; the report
# has one block per split.  `task` overrides the training task for these
# evaluations, e.g. {k_max: 6, max_steps: 3500} for the paper's protocol.
after_train: true
splits: {seen: train, unseen: test}   # block name -> scenes.split (null: leave the block out)
task: {}
