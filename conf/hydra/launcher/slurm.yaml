# @package hydra.launcher
# `hydra/launcher=slurm`: one SLURM array job per sweep (submitit).  Needs the
# `slurm` extra.  Override per cluster, e.g.
#   mosab -m hydra/launcher=slurm hydra.launcher.partition=gpu seed=0,1,2
defaults:
  - submitit_slurm
timeout_min: 720
nodes: 1
tasks_per_node: 1
cpus_per_task: 8
gpus_per_node: 1
mem_gb: 32
array_parallelism: 32
signal_delay_s: 120       # SIGUSR2 this long before the time limit (preemption checkpoint)
max_num_timeout: 3        # requeue a timed-out job up to this many times
