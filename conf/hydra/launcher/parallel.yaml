# @package hydra.launcher
# `hydra/launcher=parallel`: run sweep jobs in local worker processes (joblib).
# Keep n_jobs x threads per job <= cores.  Needs the `parallel` extra.
defaults:
  - joblib
n_jobs: 2
