"""A trained policy as an :class:`~mosab.agents.base.Agent`: prediction-only,
deterministic actions by default, with the deployment knobs of the paper's
real-robot test (action scale, softmax temperature)."""
from __future__ import annotations

import numpy as np
import torch
from omegaconf import OmegaConf
from tensordict import TensorDict
from torchrl.envs.utils import ExplorationType, set_exploration_type

from mosab.agents import checkpoint_io
from mosab.agents.actions import POLICY_ACTION
from mosab.agents.policy import SearchModel
from mosab.precision import eval_bf16
from mosab.task.core import StateInputs

#: config keys that shape the network: a checkpoint must agree on them
ARCH_KEYS = ("model", "obs.coarse_px", "obs.fine_px", "task.num_categories", "task.history", "world.geodesic.num_bins")
#: what a checkpoint brings to its evaluation: the network, what it sees and its label
ADOPTED_KEYS = ("model", "obs", "task.num_categories", "task.history", "world.geodesic", "train.bf16")


def with_checkpoint_settings(cfg):
    """``cfg`` with its checkpoint's :data:`ADOPTED_KEYS`, so that ``mosab eval
    checkpoint=<x>`` needs no preset; the scenes, episodes and eval keys stay the caller's."""
    path = checkpoint_io.of(cfg)
    ck_cfg = checkpoint_io.config(checkpoint_io.load(path), f"checkpoint {str(path)!r}")
    clash = [k for k in _command_line_keys() if k.startswith(tuple(f"{a}." for a in ADOPTED_KEYS) + ADOPTED_KEYS)
             and OmegaConf.select(ck_cfg, k) != OmegaConf.select(cfg, k)]
    if clash:
        raise _mismatch(ck_cfg, cfg, clash, "; a checkpoint brings its own model, obs and label settings: drop the override")
    out = OmegaConf.create(OmegaConf.to_container(cfg, resolve=True))
    for key in ADOPTED_KEYS:
        value = OmegaConf.select(ck_cfg, key)
        if value is not None:
            OmegaConf.update(out, key, value, merge=False, force_add=True)
    return out


def _mismatch(ck_cfg, cfg, keys, hint: str = ""):
    """The one-line error for the ``keys`` on which a checkpoint and an evaluation disagree."""
    from mosab.errors import ConfigError

    return ConfigError("checkpoint and evaluation config differ in: " + ", ".join(
        f"{k} ({OmegaConf.select(ck_cfg, k)} vs {OmegaConf.select(cfg, k)})" for k in keys) + hint)


class LearnedAgent:
    needs_observation = True

    def __init__(self, model: SearchModel, deterministic: bool = True, temperature: float = 1.0,
                 bf16: bool = False, inflate_m: float = 0.0, ground_truth_direction: bool = False,
                 inputs: StateInputs = StateInputs()):
        self.model, self.deterministic = model, deterministic
        self.temperature, self.bf16 = temperature, bf16  # eval.action_scale is applied by run_episodes
        self.inflate_m = inflate_m
        self.ground_truth_direction = ground_truth_direction
        self.inputs = inputs  # the model's own (a checkpoint's model config: StateInputs.of)

    def reset(self, task, env_ids: np.ndarray) -> None:
        # prediction-only, as the paper evaluates; the ground truth only as a diagnostic
        # (eval.ground_truth_direction: the policy with a perfect predictor)
        task.pred_episode[env_ids] = not self.ground_truth_direction
        task.inputs = self.inputs

    @torch.no_grad()
    def act(self, task, obs: dict) -> tuple[np.ndarray, np.ndarray | None]:
        m = self.model
        if self.inflate_m > 0:
            o = task.obs_cfg
            obs = {**obs, "coarse_map": inflate_obstacles(obs["coarse_map"], task.palette, self.inflate_m / (o.coarse_m / o.coarse_px)),
                   "fine_map": inflate_obstacles(obs["fine_map"], task.palette, self.inflate_m / (o.fine_m / o.fine_px))}
        device = next(m.encoder.parameters()).device
        td = TensorDict({k: torch.from_numpy(np.ascontiguousarray(obs[k])) for k in ("coarse_map", "fine_map", "state")},
                        batch_size=[task.num_envs]).to(device)
        kind = ExplorationType.DETERMINISTIC if self.deterministic else ExplorationType.RANDOM
        with torch.autocast(device.type, dtype=torch.bfloat16, enabled=self.bf16):
            m.encode(td)
        with set_exploration_type(kind):
            m.actor(td)
        action = m.action.to_env(td[POLICY_ACTION]).clamp(-1, 1).cpu().numpy()
        pred = None
        if m.head is not None:
            out = m.head(m.head_input(td["map_feat"], td["state"])).float()
            pred = m.head.distribution(out, self.temperature).cpu().numpy()
        return action.astype(np.float64), pred


def inflate_obstacles(crops: np.ndarray, palette, radius_px: float) -> np.ndarray:
    """Grow walls and furniture into free space by ``radius_px`` in uint8 crops
    [N, 3, S, S] (the deployment knob ``eval.inflate_m``; evaluation only)."""
    import cv2

    r = int(round(radius_px))
    if r < 1:
        return crops
    obstacle = [palette.wall, palette.shelf, palette.sofa, palette.table, palette.sink, palette.bed, palette.cabinet]
    kernel = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * r + 1, 2 * r + 1))
    hwc = crops.transpose(0, 2, 3, 1)
    is_obst = np.zeros(hwc.shape[:3], bool)
    for colour in obstacle:
        is_obst |= (hwc == np.array(colour, np.uint8)).all(-1)
    free = (hwc == np.array(palette.free, np.uint8)).all(-1)
    out = hwc.copy()
    for n in range(len(crops)):  # a few crops per evaluation step, not a training hot path
        grown = cv2.dilate(is_obst[n].astype(np.uint8), kernel).astype(bool) & free[n]
        out[n][grown] = palette.wall
    return np.ascontiguousarray(out.transpose(0, 3, 1, 2))


def _command_line_keys() -> list[str]:
    """The keys this Hydra job's command line set (none outside a Hydra job)."""
    try:
        from hydra.core.hydra_config import HydraConfig

        overrides = HydraConfig.get().overrides.task
    except ValueError:  # not inside a Hydra job (the API)
        return []
    return [o.split("=", 1)[0].lstrip("+~") for o in overrides if "=" in o]


def load_agent(cfg, task) -> LearnedAgent:
    """The agent of ``cfg.checkpoint`` (a run folder or a file), built with the
    checkpoint's own model config; the evaluation's obs/task must match it."""
    path = checkpoint_io.of(cfg)
    st = checkpoint_io.load(path)
    ck_cfg = checkpoint_io.config(st, f"checkpoint {str(path)!r}")
    diff = [k for k in ARCH_KEYS if k != "model"  # the model comes from the checkpoint itself
            and OmegaConf.select(ck_cfg, k) != OmegaConf.select(cfg, k)]
    if diff:
        raise _mismatch(ck_cfg, cfg, diff)
    model = checkpoint_io.load_model(st, task)
    ev = cfg.eval
    device = next(model.encoder.parameters()).device
    return LearnedAgent(model, deterministic=not bool(ev.stochastic),
                        temperature=float(ev.temperature) * float(ck_cfg.model.head.temperature),
                        bf16=eval_bf16(ev.bf16, ck_cfg.train.bf16, device), inflate_m=float(ev.inflate_m),
                        ground_truth_direction=bool(ev.ground_truth_direction), inputs=StateInputs.of(ck_cfg.model))
