arm: ours
seed: 0
device: cpu
command: train
what: null
checkpoint: null
shipped: false
world:
  num_envs: 64
  cell_m: 0.033
  max_goals: 6
  goal_radius_m: 0.15
  robot:
    radius_m: 0.18
    max_linear_mps: 0.5
    max_angular_rps: 1.0
    control_hz: 10.0
    substeps: 4
  camera:
    num_rays: 128
    fov_deg: 79.0
    min_range_m: 0.05
    max_range_m: 5.6
    offset_m: 0.0
  geodesic:
    connectivity: 8
    margin_m: 0.2
    penalty: 4.0
    label: sight
    sight_horizon_m: 4.0
    waypoint_m: 0.5
    num_bins: 12
task:
  num_categories: 6
  k_min: 1
  k_max: 3
  fixed_k: null
  min_start_dist_m: 3.0
  min_target_sep_m: 1.0
  all_categories_present: false
  found_dist_m: 1.3
  found_metric: euclidean
  reward_found: 10.0
  reward_time: -0.0025
  reward_distance_weight: 1.0
  reward_collision: -0.1
  max_collisions: 600
  max_steps: 1000
  history: 16
  direction_label: waypoint
obs:
  coarse_px: 64
  coarse_m: 14.784
  fine_px: 48
  fine_m: 3.168
  trace_radius_m: 0.065
  palette: {}
model:
  fusion: late
  hidden: 64
  map_proj: 32
  init: pretrain
  target_hint: true
  encoder:
    coarse:
      name: small_cnn
      channels: 32
    fine:
      name: small_cnn
      channels: 32
  head:
    name: waypoint_bins
    weight: 0.1
    temperature: 1.0
    hidden:
    - 256
    - 128
    mapped_weight: 1.0
    state_slots:
    - pred_history
    - pose_var
    - pred_circvar
    - collision
    - collision_recent
    - goal
    - target
  action:
    name: diffdrive_gaussian
    log_std_init: -1.0
    reverse: false
    linear_init: 0.6
train:
  total_steps: 4500000
  task: {}
  num_envs: 64
  rollout_steps: 64
  minibatch: 512
  epochs: 2
  lr: 0.0003
  lr_schedule: linear
  adam_eps: 1.0e-05
  clip: 0.1
  entropy: 0.0
  value_coef: 0.5
  max_grad_norm: 0.5
  gamma: 0.99
  gae_lambda: 0.95
  reward_scale: 1.0
  head_augment: mirror_rot90
  actor_warmup_updates: 10
  bf16: auto
  channels_last: true
  fused_adam: true
  threads: 1
  eval_every: 25
  eval_episodes_per_scene: 3
  eval_scenes: 8
  checkpoint_every: 10
  keep_checkpoints: 3
  progress: false
bench:
  steps: 2000
  repeats: 3
  num_envs:
  - 1
  - 16
  - 64
  threads: 2
  updates: 3
  side_by_side: true
  profile: false
  pretrain_share: 0.02
  sb3_vec: auto
  adaptation:
    lr: null
    head_weight: null
  predictor:
    behaviour: sgolam
    action_noise: 0.0
    budget: default
    epochs: null
    lr: 0.0005
    actor_weight: 0.0
    actor_min_linear: 0.0
    relabel: null
    relabel_steps: null
    augment: none
    train_scenes: null
    cache: null
pretrain:
  teacher: sgolam
  action_noise: 0.3
  num_envs: 16
  steps: 27000
  stride: 2
  epochs: 8
  lr: 0.0005
  augment: mirror_rot90
  actor_weight: 1.0
  actor_min_linear: 0.1
  seed: 0
  cache: ~/.cache/mosab/pretrain
  out: null
show:
  out: reports/world
  scenes: 4
  steps: 600
  scene_index: 0
report:
  auto: true
  name: paper-study
  out: reports
  runs: []
  reference: ours
  note: 'The paper''s study on 2 CPU cores: CPU preset, 2M env steps per learned run;
    the paper''s protocol (k = 1-6, 3,500 steps, 75 episodes per scene) on the 8 iGibson
    training plans (seen) and 8 procedural test apartments (unseen).'
  resamples: 10000
  paired_resamples: 2000
  seed: 0
  trajectories: 4
  records: false
export:
  format: torch_export
  out: null
  name: null
  action_scale: 0.55
  temperature: 0.1
  inflate_m: 0.05
scenes:
  source: mix
  split: train
  parts:
    procedural:
      source: procedural
      num_scenes: 100
      base_seed: 0
      weight: 0.5
    igibson:
      source: igibson
      root: ../shared/scenes/igibson
      wall_erode_m: 0.15
      weight: 0.5
      optional: true
curriculum:
  name: paper
  start: 0.16
  step: 0.02
  every: 4
  threshold: 0.5
  window: 32
  cap: 0.72
  gate: all
grad_stop:
  name: none
eval:
  episodes_per_scene: 75
  k: null
  seed: 1000
  num_envs: 64
  pick: latest
  stochastic: false
  bf16: auto
  ground_truth_direction: false
  action_scale: 1.0
  inflate_m: 0.0
  temperature: 1.0
  figures: 0
  video: false
  num_scenes: 8
  stuck_window_s: 10.0
  stuck_m: 0.3
  after_train: true
  splits:
    seen: igibson:train
    unseen: procedural:test
  task:
    k_max: 6
    max_steps: 3500
