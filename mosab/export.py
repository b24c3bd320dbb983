"""`mosab export checkpoint=<run dir or file>`: a trained policy as one standalone
inference file for a real robot.

The file is a ``torch.export`` ExportedProgram (``torch.export.save``): it loads
with ``torch.export.load`` and plain torch, without mosab, torchrl or tensordict.
Its program maps ``(coarse_map uint8 [B,3,S,S], fine_map uint8 [B,3,s,s], state
float32 [B,D])`` to ``(action float32 [B,2], prediction float32 [B,num_bins])``,
exactly what :class:`~mosab.agents.learned.LearnedAgent` hands the env with
deterministic actions: the policy's deterministic action after the action
parametrisation's squashing/clipping, times ``export.action_scale`` (what the
robot gets), and the head's distribution at ``export.temperature``.  A map-only
model (no head) outputs the uniform distribution.  The program takes the state as
given: the caller fills the state's ``direction`` slot with the previous step's
``prediction`` output (uniform at the first step), as prediction-only
evaluation does.  ``export.inflate_m`` is a property of the map the caller draws,
so it is only recorded.  The knobs, the crop sizes, the state layout and the
provenance go into the file as ``mosab.json`` (``extra_files``).

Exported in float32: the training's bf16 autocast of the encoders is not used.
"""
from __future__ import annotations

import json
from dataclasses import asdict
from pathlib import Path

import numpy as np
import torch
from torch import nn

from mosab.errors import ConfigError

# export.format (mosab/guard.py): torch_export for a robot, checkpoint for a shipped agent of
# checkpoints/ (mosab/ship.py). ONNX would need the onnx package, which is not a dependency.
META_FILE = "mosab.json"  # the metadata's name among the program's extra_files
EXPORT_DIR, PROGRAM_FILE = "export", "policy.pt2"
EXAMPLE_BATCH = 2  # torch.export specialises a dimension traced at size 1, so trace the batch at 2

#: what each state slot holds (mosab/task/state.py), for whoever builds the vector on the robot
SLOT_CONTENT = {
    "direction": "the previous step's prediction output (uniform 1/num_bins at the first step)",
    "pred_history": "the history's earlier prediction outputs, oldest first, [history, num_bins] (zeros at reset)",
    "pose_var": "variance (ddof 0, m^2) of x and of y over the last `history` positions",
    "pred_circvar": "circular variance in [0, 1] of the arg-max bin angles of the last `history` predictions",
    "collision": "1 if the last step collided, else 0",
    "collision_recent": "fraction of the last `history` steps with a collision",
    "prev_action": "the action just executed (the previous action output), in [-1, 1]",
    "goal": "1 per still-wanted target category, else 0",
    "target": "with target_hint only: per bin, how close a still-wanted target comes in the coarse crop (target_note)",
}


class DeployedPolicy(nn.Module):
    """The checkpoint's encoder, actor and head as :meth:`LearnedAgent.act` runs them
    (deterministic actions, no bf16), plus the action scale and the temperature."""

    def __init__(self, model, temperature: float, action_scale: float):
        super().__init__()
        self.encoder, self.actor, self.head = model.encoder, model.actor, model.head
        self.to_env = model.action.to_env  # a plain function of the parametrisation, no parameters
        self.register_buffer("head_index", model.head_index.clone(), persistent=False)
        self.num_bins, self.temperature, self.action_scale = model.num_bins, temperature, action_scale

    def forward(self, coarse_map: torch.Tensor, fine_map: torch.Tensor, state: torch.Tensor):
        from tensordict import TensorDict
        from torchrl.envs.utils import ExplorationType, set_exploration_type

        from mosab.agents.actions import POLICY_ACTION

        # the same tensordict modules and exploration type as LearnedAgent, so the
        # deterministic action is torchrl's own (mean, squashed mean or mode); export
        # traces through them to plain aten ops
        td = TensorDict({"coarse_map": coarse_map, "fine_map": fine_map, "state": state},
                        batch_size=[coarse_map.shape[0]])
        self.encoder(td)
        map_feat = td["map_feat"].float()
        td["map_feat"] = map_feat
        with set_exploration_type(ExplorationType.DETERMINISTIC):
            self.actor(td)
        action = self.to_env(td[POLICY_ACTION]).clamp(-1, 1).float() * self.action_scale
        if self.head is None:  # map-only: no prediction, so the uniform distribution
            return action, state.new_full((state.shape[0], self.num_bins), 1.0 / self.num_bins)
        out = self.head(torch.cat([map_feat, state[:, self.head_index]], -1)).float()
        return action, self.head.distribution(out, self.temperature).float()


def model_from_checkpoint(st: dict, source: str = "the checkpoint"):
    """The checkpoint's model, built from its own config (no world or task needed:
    only the crop sizes shape the network), weights loaded, in eval mode."""
    from mosab.agents import checkpoint_io
    from mosab.agents.policy import build_model

    cfg = checkpoint_io.config(st, source)
    for part in ("coarse", "fine"):  # pre-trained ResNet weights: the checkpoint holds them already
        node = cfg.model.encoder[part]
        if node is not None and node.get("weights"):  # only resnet18 has the key
            node.weights = None
    px = {k: int(cfg.obs[f"{k}_px"]) for k in ("coarse", "fine")}
    obs = {f"{k}_map": np.zeros((1, 3, p, p), np.uint8) for k, p in px.items()}
    model = build_model(cfg, obs, int(cfg.world.geodesic.num_bins), int(cfg.task.history),
                        int(cfg.task.num_categories))
    modules = model.modules()
    checkpoint_io.check_model(modules, st)
    modules.load_state_dict(st["model"])
    modules.eval()
    return model, cfg


def export_program(model, cfg, temperature: float, action_scale: float) -> torch.export.ExportedProgram:
    """The ExportedProgram of ``model`` with a dynamic batch dimension."""
    from mosab.task.core import StateInputs
    from mosab.task.state import state_dim_of

    policy = DeployedPolicy(model, temperature, action_scale).eval()
    policy.requires_grad_(False)  # inference only: the robot's outputs carry no autograd graph
    b, S, s = EXAMPLE_BATCH, int(cfg.obs.coarse_px), int(cfg.obs.fine_px)
    d = state_dim_of(StateInputs.of(cfg.model).slots(int(cfg.world.geodesic.num_bins), int(cfg.task.history),
                                                     int(cfg.task.num_categories)))
    example = (torch.zeros(b, 3, S, S, dtype=torch.uint8), torch.zeros(b, 3, s, s, dtype=torch.uint8),
               torch.zeros(b, d))
    batch = torch.export.Dim("batch", min=1)
    with torch.no_grad():
        return torch.export.export(policy, example, dynamic_shapes={
            "coarse_map": {0: batch}, "fine_map": {0: batch}, "state": {0: batch}})


def metadata(cfg, ck_path: Path, knobs: dict, temperature_applied: float, has_head: bool) -> dict:
    """Everything the robot side needs to feed the program, and where it came from."""
    import mosab
    from mosab.mapping.frontier import INNER_RADIUS_M, SCALE_M
    from mosab.mapping.palette import Palette
    from mosab.task.core import StateInputs
    from mosab.task.state import state_dim_of

    nb, hist, cats = int(cfg.world.geodesic.num_bins), int(cfg.task.history), int(cfg.task.num_categories)
    inputs = StateInputs.of(cfg.model)
    sl = inputs.slots(nb, hist, cats)
    o, robot = cfg.obs, cfg.world.robot
    return {
        "format": "torch_export", "mosab_version": mosab.__version__, "torch_version": torch.__version__,
        "checkpoint": str(ck_path.resolve()), "arm": cfg.arm, "dtype": "float32 (no bf16 autocast)",
        "inputs": {"coarse_map": f"uint8 [B,3,{o.coarse_px},{o.coarse_px}]",
                   "fine_map": f"uint8 [B,3,{o.fine_px},{o.fine_px}]", "state": f"float32 [B,{state_dim_of(sl)}]"},
        "outputs": {"action": "float32 [B,2]: (v, w) in [-1,1], action_scale applied; v = a0 * max_linear_mps, "
                              "w = a1 * max_angular_rps (counter-clockwise)",
                    "prediction": f"float32 [B,{nb}]: distribution over direction bins at the temperature"
                                  + ("" if has_head else " (map-only model: always uniform)")},
        "batch": "dynamic (B >= 1)",
        "action_scale": knobs["action_scale"], "temperature": knobs["temperature"],
        "temperature_applied": temperature_applied,  # export.temperature x the model's own head temperature
        "inflate_m": knobs["inflate_m"],
        "inflate_note": "not applied by the program: draw walls and furniture grown by inflate_m into free space",
        "obs": {"coarse_px": int(o.coarse_px), "coarse_m": float(o.coarse_m), "fine_px": int(o.fine_px),
                "fine_m": float(o.fine_m), "trace_radius_m": float(o.trace_radius_m),
                "palette": asdict(Palette.from_dict(o.palette))},
        "robot": {"max_linear_mps": float(robot.max_linear_mps), "max_angular_rps": float(robot.max_angular_rps),
                  "control_hz": float(robot.control_hz)},
        "num_bins": nb, "bins": "bin i centred at i * 360/num_bins degrees, 0 straight ahead, counter-clockwise",
        "history": hist, "num_categories": cats, "has_head": has_head,
        "action_parametrisation": str(cfg.model.action.name),
        "state": {"dim": state_dim_of(sl), "slots": {k: [v.start, v.stop] for k, v in sl.items()},
                  "content": SLOT_CONTENT},
        # model.target_hint: the state ends in the target slot, read off the coarse crop
        "target_hint": inputs.target_hint,
        "target_note": f"if target_hint, the num_bins values at state.slots.target are, per bin, exp(-d / {SCALE_M} m) of the "
                       "shortest 8-connected path over free, trace or door coarse-crop pixels from the "
                       f"{INNER_RADIUS_M} m disc to a pixel 4-adjacent to one of a still-wanted target's colour "
                       "(palette.targets) at least that far out, in the bin where the path leaves the disc, 0 "
                       "where none (target_path_closeness; mosab/mapping/frontier.py)",
    }


def _options(cfg) -> dict:
    """The ``export`` config values (checked when the job started: mosab/guard.py)."""
    ex = cfg.export
    return {"format": str(ex.format), "out": ex.out, "name": ex.name, "action_scale": float(ex.action_scale),
            "temperature": float(ex.temperature), "inflate_m": float(ex.inflate_m)}


def default_out(src: Path, ck_path: Path) -> Path:
    """``<run dir>/export/policy.pt2`` for a run folder; ``./<name>.pt2`` in the working
    directory for a shipped agent (its folder sits inside the package when mosab is
    installed); ``<name>.pt2`` next to any other checkpoint file."""
    from mosab.agents.checkpoint_io import shipped_dir

    if src.is_dir():
        return src / EXPORT_DIR / PROGRAM_FILE
    if ck_path.resolve().parent == shipped_dir().resolve():
        return Path.cwd() / ck_path.with_suffix(".pt2").name
    return ck_path.with_suffix(".pt2")


def export(cfg) -> dict:
    """Write the program of ``cfg.checkpoint``; returns the summary."""
    from mosab import io
    from mosab.agents import checkpoint_io

    opts = _options(cfg)
    src = Path(str(cfg.checkpoint)).expanduser()
    ck_path = checkpoint_io.of(cfg)  # a bare name is a shipped agent
    if not ck_path.exists():
        raise ConfigError(f"checkpoint={str(src)!r} does not exist; pass a training run folder, a "
                          f"checkpoints/*.pt file or a shipped agent's name")
    st = checkpoint_io.load(ck_path)
    model, ck_cfg = model_from_checkpoint(st, f"checkpoint {str(ck_path)!r}")
    if opts["format"] == "checkpoint":
        from mosab.ship import ship

        return ship(src, ck_path, st, str(ck_cfg.arm), opts["name"], opts["out"])
    temperature = opts["temperature"] * float(ck_cfg.model.head.temperature)  # as load_agent
    program = export_program(model, ck_cfg, temperature, opts["action_scale"])
    meta = metadata(ck_cfg, ck_path, opts, temperature, model.head is not None)
    out = Path(opts["out"]).expanduser() if opts["out"] else default_out(src, ck_path)
    io.atomic_write(out, lambda p: torch.export.save(program, p, extra_files={META_FILE: json.dumps(meta)}))
    return {"out": str(out), "format": opts["format"], "checkpoint": str(ck_path),
            **{k: opts[k] for k in ("action_scale", "temperature", "inflate_m")},
            "num_bins": meta["num_bins"], "state_dim": meta["state"]["dim"], "has_head": meta["has_head"],
            "bytes": out.stat().st_size}


def run(cfg, run_dir: Path) -> dict:
    """The `mosab export` job: the file, its path, then the summary as the last stdout line."""
    torch.set_num_threads(int(cfg.train.threads))  # share the cores like the other jobs
    summary = export(cfg)
    print(summary["out"])
    print(json.dumps(summary, sort_keys=True))
    return summary
