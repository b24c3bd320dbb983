# mosab's base configuration: the paper's setting.  Groups (one per component
# kind) are chosen by registered name; ablations live in ablations/ and are
# applied with `+ablation=<name>` (see README).
defaults:
  - scenes: procedural
  - encoder: paper       # model.encoder: paper (resnet18 + nature_cnn) | nature | small
  - head: waypoint_bins  # model.head: waypoint_bins | goal_polar | none
  - action: diffdrive_gaussian   # model.action: diffdrive_gaussian | diffdrive_tanh | discrete
  - curriculum: paper    # paper | gt_only | pred_only | constant | linear
  - grad_stop: none      # none | pred_episodes | always
  - eval: default
  - agent: null          # a non-learned agent for `mosab eval` (sgolam | oracle | random)
  - _self_
  - preset: null         # paper | cpu | smoke: sizes and budgets (conf/preset/), over the base

arm: ours          # this configuration's name in reports; each ablation sets its own
seed: 0            # drives python, numpy, torch and every environment
device: cpu
command: ???       # set by the CLI: `mosab <command>`
what: null         # the target of `mosab bench <what>` / `mosab show <what>`
checkpoint: null   # `mosab eval checkpoint=<run dir, file or shipped name>`: evaluate a trained agent
shipped: false     # a learned arm evaluates the shipped agent checkpoints/<arm>.pt instead of training (`make run`)

world:
  num_envs: 16
  cell_m: 0.033          # grid resolution of scenes and the semantic map
  max_goals: 6
  goal_radius_m: 0.15
  robot:                 # LoCoBot-like differential drive at 10 Hz
    radius_m: 0.18
    max_linear_mps: 0.5
    max_angular_rps: 1.0
    control_hz: 10.0
    substeps: 4
  camera:                # 2D semantic depth scan
    num_rays: 128
    fov_deg: 79.0
    min_range_m: 0.05
    max_range_m: 5.6
    offset_m: 0.0
  geodesic:
    connectivity: 8      # 8 or 16
    margin_m: 0.2        # waypoint paths keep 0.2 m from obstacles where passages allow
    penalty: 4.0
    label: sight         # sight: first leg of the string-pulled shortest path (any angle) | grid: the grid walk
    sight_horizon_m: 4.0 # sight: how far along the path its first corner is looked for
    waypoint_m: 0.5      # grid: the label's lookahead along the path (paper: 0.4-0.55 m)
    num_bins: 12

task:                    # episodes, found rule, rewards, episode ends (paper values)
  num_categories: 6
  k_min: 1
  k_max: 6
  fixed_k: null          # an int: exactly k targets (evaluation per k)
  min_start_dist_m: 3.0  # geodesic start -> target
  min_target_sep_m: 1.0
  all_categories_present: false   # the reference code's habit (unwanted ones drawn as found)
  found_dist_m: 1.3
  found_metric: euclidean         # or geodesic
  reward_found: 10.0
  reward_time: -0.0025
  reward_distance_weight: 1.0     # times the decrease of the geodesic distance to the closest target
  reward_collision: -0.1          # the paper; its code used -0.15
  max_collisions: 600
  max_steps: 3500
  history: 16
  direction_label: waypoint       # GT direction input (one-hot): waypoint bin | goal (the closest target's bearing)

obs:                     # egocentric crops of the semantic map (paper sizes)
  coarse_px: 224
  coarse_m: 14.784       # 224 px x 6.6 cm (the paper rounds to 14.8 m)
  fine_px: 84
  fine_m: 2.772          # 84 px x 3.3 cm
  trace_radius_m: 0.065
  palette: {}            # overrides of mosab.mapping.palette.Palette, e.g. {free: [0, 0, 255]}

model:
  fusion: late           # late (state MLP + narrow LayerNorm'd map projection) | early (the paper's SB3 MLP)
  hidden: 64             # actor and critic MLP width
  map_proj: 32           # width of the map projection in late fusion
  # pretrain (the method): the cloned start of the `pretrain:` section, found in its cache or made there |
  # a file (a clone of `mosab pretrain pretrain.out=<file>`) | null (pure RL, +ablation=pure_rl);
  # its env steps count toward train.total_steps
  init: pretrain
  # true: the state vector ends in a target slot, per direction bin exp(-d / 3 m) of the shortest
  # path over the coarse crop's free space to a still-wanted target the map shows
  # (mosab/mapping/frontier.py::target_path_closeness); what SGoLAM plans along once it has seen
  # one; the policy and the head read it (+ablation=no_target_hint: off)
  target_hint: true

train:                   # PPO (paper values; the paper's "num mini batch 64" was a minibatch of 64 samples)
  total_steps: 4500000
  # Overrides of `task` for the training episodes alone, e.g. {k_max: 6, max_steps: 3500}.
  # Every evaluation (periodic, `mosab eval`, a study's blocks)
  # keeps `task` (and `eval.task`), so arms that train on different episodes are still
  # judged on the same ones. Not the model's shape: num_categories and history stay in `task`.
  task: {}
  num_envs: ${world.num_envs}
  rollout_steps: 2048    # per env and update
  minibatch: 64
  epochs: 4
  lr: 1.0e-4
  # constant | linear: from lr towards 0 at total_steps, per update (CleanRL's annealing;
  # the method; +ablation=lr_constant: off). A resume that raises total_steps follows the new total
  lr_schedule: linear
  adam_eps: 1.0e-5
  clip: 0.1
  entropy: 0.005
  value_coef: 0.5
  max_grad_norm: 0.5
  gamma: 0.99
  gae_lambda: 0.95
  reward_scale: 1.0
  # the head also learns from a copy of each minibatch in another of the view's symmetries (mosab/agents/mirror.py):
  # none (+ablation=no_head_symmetries) | mirror (left-right) | rot90 (1-3 quarter turns) | mirror_rot90 (one of the square's 7)
  head_augment: mirror_rot90
  # updates at the start in which only the critic and the head learn (the PPO losses leave the shared
  # encoder alone): the actor stays as model.init left it while the value function catches up (a
  # cloned actor meets a random critic; Ramrakhya et al. 2023, PIRLNav). 0: off
  actor_warmup_updates: 10
  bf16: auto             # bf16 autocast for the encoders: auto = where the hardware computes bf16 (CPU AMX or AVX512-BF16, CUDA), float32 elsewhere (mosab/precision.py)
  channels_last: true
  fused_adam: true
  threads: 2             # torch threads
  eval_every: 10         # updates between periodic evaluations (0: never)
  eval_episodes_per_scene: 2
  eval_scenes: 8
  checkpoint_every: 5    # updates
  keep_checkpoints: 3
  progress: auto         # auto (a TTY and not CI) | true | false

bench:
  steps: 2000            # control steps per measurement
  repeats: 3             # the median over repeats is reported
  num_envs: [1, 16, 64]
  threads: 2             # numba threads
  updates: 3             # `bench train`: measured PPO updates (after one warm-up)
  side_by_side: true     # `bench train`: also time two 1-thread training processes together (a study on 2 cores)
  profile: false         # `bench train`: also torch.profiler's table of one update -> <run dir>/profile.txt
  pretrain_share: 0.02   # `bench train`: the share of the pre-training stage's teacher steps it times (minutes_to_shipped_agent)
  sb3_vec: auto          # `bench sb3`: SB3's VecEnv: dummy | subproc | auto (the faster on a short probe)
  adaptation:            # `bench adaptation checkpoint=<run>` (mosab/train/adaptation.py): frozen against live success
    lr: null             # null: the run's train.lr (0: live updates leave the weights as they are)
    head_weight: null    # null: the run's model.head.weight (0: live updates never see the labels of the episodes in flight)
  predictor:             # `bench predictor` (mosab/eval/predictor.py); checkpoint=<run> adds variants B and C
    behaviour: sgolam    # whose rollouts make the datasets: sgolam | oracle | random | checkpoint
    action_noise: 0.0    # Gaussian noise added to the behaviour's actions (e.g. a noisy oracle)
    budget: default      # tiny | default (<= 15 min on 2 cores) | large (3x the train data, the same test data)
    epochs: null         # supervised epochs (null: the budget's)
    lr: 5.0e-4           # Adam, for variants A and B
    # > 0: variant A's actor also learns the behaviour's actions (behaviour cloning: squared error of its
    # mean action, this weight against the head's cross-entropy); with model.init=<file> or pretrain the bench
    # also scores that clone (P_clone_head, P_clone_actor)
    actor_weight: 0.0
    # the clone learns only from commands at least this fast (a fraction of full speed): 0.1 leaves out
    # SGoLAM's opening scan and turns in place, which a clone repeats for ever (docs/experiments.md)
    actor_min_linear: 0.0
    # a run (or checkpoint file): its agent drives further training rollouts and the behaviour labels them with
    # what it would command there (DAgger); the labels and the test data are as without
    relabel: null
    relabel_steps: null  # env steps per env of those rollouts (null: the budget's train steps); they count as pre-training
    # none | mirror | rot90 | mirror_rot90: A (and B) also learn from samples mirrored left-right and / or turned by
    # quarter turns (mosab/agents/mirror.py); A_scratch_symmetric scores A's answers averaged over those symmetries
    augment: none
    train_scenes: null   # training-data apartment pool (null: scenes.num_scenes); the test data keeps scenes.num_scenes
    cache: null          # a folder: keep the datasets there and read them back when nothing that makes them changed

pretrain:                # `mosab pretrain`, model.init=pretrain (mosab/pretrain/stage.py): the clone a run starts from
  teacher: sgolam        # a registered agent (`mosab list`) drives the envs of the training task
  action_noise: 0.3      # Gaussian noise on its commands: the data also shows recoveries from its mistakes
  num_envs: 16           # the teacher's envs (not world.num_envs)
  steps: 27000           # env steps per env: x num_envs = the teacher env steps, part of train.total_steps
  stride: 2              # every stride-th step is a sample
  epochs: 8
  lr: 5.0e-4             # Adam
  augment: mirror_rot90  # none | mirror | rot90 | mirror_rot90: each sample also mirrored and / or turned
  actor_weight: 1.0      # > 0: the actor clones the teacher's commands (this weight against the head's loss)
  actor_min_linear: 0.1  # ... those at least this fast (a fraction of full speed): not SGoLAM's turns in place
  seed: ${seed}          # the run's: a seed interval covers the whole pipeline
  cache: "${oc.env:MOSAB_CACHE,'~/.cache/mosab'}/pretrain"  # clones by the hash of all that decides them
  out: null              # a file: also write the clone there (for model.init=<file>)

show:
  out: reports/world     # `mosab show world` writes its pictures and page here
  scenes: 4              # procedural apartments per split in the world tour
  steps: 600             # rollout length per scene
  scene_index: 0         # `mosab show scene`: which scene of the source

report:                  # `mosab report <folders> [name=...]`, and after every `mosab -m` study
  auto: true             # write the report when a multirun of `mosab train` ends (Hydra callback)
  name: null             # reports/<name>/; null: the sweep folder's name
  out: reports
  runs: []               # set by `mosab report <folder> ...`: run or sweep folders, or reports with records/
  reference: ours        # the arm every other arm is compared with on the same episodes
  note: ""               # a line quoted under the title (e.g. the training budget); "": the records' note, else the study's
  resamples: 10000       # bootstrap resamples over seeds (tables)
  paired_resamples: 2000 # two-level bootstrap of the paired comparisons
  seed: 0                # the bootstrap's seed: the report is a pure function of the run folders
  trajectories: 4        # episodes in the trajectory grid (from eval.figures of each arm)
  records: false         # also write all it reads of the runs to <report>/records/ (four files, whatever the number of runs): `mosab report <report>` rebuilds it

export:                  # `mosab export checkpoint=<run dir, file or shipped name>`: a standalone policy file for a robot
  format: torch_export   # torch_export: an ExportedProgram (.pt2) that loads with plain torch, without mosab | checkpoint: a shipped agent (mosab/ship.py)
  out: null              # null: <run dir>/export/policy.pt2; a shipped agent (its name or a file of checkpoints/): ./<name>.pt2 in the working directory; another checkpoint file: <name>.pt2 next to it; checkpoint: checkpoints/<name>.pt
  name: null             # checkpoint: the shipped agent's name (null: the run's arm); `mosab eval checkpoint=<name>`
  # The paper's real-robot knobs, recorded in the file's metadata (mosab.json):
  action_scale: 0.55     # applied inside the program: its action output is what the robot gets
  temperature: 0.1       # softmax temperature of the prediction, applied inside the program
  inflate_m: 0.05        # obstacle inflation of the map the robot draws: recorded only (the caller's map)

hydra:
  callbacks:
    report:
      _target_: mosab.report.callback.ReportCallback
  run:
    dir: runs/${command}/${now:%Y-%m-%d_%H-%M-%S}
  sweep:
    dir: multirun/${now:%Y-%m-%d_%H-%M-%S}
    subdir: ${hydra.job.num}
  job:
    chdir: false
