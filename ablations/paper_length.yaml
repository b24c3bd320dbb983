# @package _global_
# Training episodes as the paper's: 1-6 targets and at most 3,500 steps, against the
# CPU preset's 1-3 targets and 1,000 steps; evaluations keep the protocol's episodes
# (train.task overrides the training episodes only). The agent then meets, in training,
# the states its paper-protocol evaluations end in: after 1,000 steps, and pinned against
# a wall until the 600-collision limit (docs/learning.md, session 10). At 0.6M env
# steps (seeds 0 / 1, reports/episode-length-0.6M) it succeeds in 42.5 / 30.8% of the
# paper-protocol episodes against 23.3 / 23.3% for `ours` (+13.3 pp, 95% interval
# [+1.7, +25.0]) and in 26.7 / 28.3% of the 1,000-step ones (+6.7 pp [-3.3, +16.7]).
# (Those runs set `task` itself, so their periodic evaluations were paper-length too.)
# With today's fast start (session 15, 0.6M, seeds 0 / 1, reports/fast-start-2M) it gives
# nothing: the paper's protocol 30.0 / 30.0% against 40.0 / 30.0% (-5.0 pp [-15.8, +5.4]),
# unseen -3.3 pp [-15.0, +6.7]; fewer collision-limit endings, more timeouts.
arm: paper_length
train:
  task:
    k_max: 6
    max_steps: 3500
