# mosab's base configuration: the paper's setting.  Groups (one per component
# kind) are chosen by registered name; ablations live in ablations/ and are
# applied with `+ablation=<name>` (see README).
defaults:
  - scenes: procedural
  - _self_

arm: ours          # this configuration's name in reports; each ablation sets its own
seed: 0            # drives python, numpy, torch and every environment
device: cpu
command: ???       # set by the CLI: `mosab <command>`
what: null         # the target of `mosab bench <what>` / `mosab show <what>`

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
    waypoint_m: 0.5      # the label's lookahead along the path (paper: 0.4-0.55 m)
    num_bins: 12

bench:
  steps: 2000            # control steps per measurement
  repeats: 3             # the median over repeats is reported
  num_envs: [1, 16, 64]
  threads: 2             # numba threads

show:
  out: reports/world     # `mosab show world` writes its pictures and page here
  scenes: 4              # procedural apartments per split in the world tour
  steps: 600             # rollout length per scene
  scene_index: 0         # `mosab show scene`: which scene of the source

hydra:
  run:
    dir: runs/${command}/${now:%Y-%m-%d_%H-%M-%S}
  sweep:
    dir: multirun/${now:%Y-%m-%d_%H-%M-%S}
    subdir: ${hydra.job.num}
  job:
    chdir: false
