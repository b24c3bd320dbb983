"""A teacher's data and the supervised training on it: what pre-training (:mod:`mosab.pretrain.stage`)
and ``mosab bench predictor`` (:mod:`mosab.eval.predictor`) share.

A teacher (a registered agent, e.g. SGoLAM) drives every env of a task; every ``stride``-th
step's crops, state, labels (the waypoint bin, the closest target's bearing, angle and distance,
whether it is on the map), the episode kind and the teacher's own command are kept.  The model's
encoder and prediction head then learn the labels, and with ``actor_weight`` its actor the
commands (behaviour cloning).
"""
from __future__ import annotations

import hashlib
import json
import math
from dataclasses import dataclass, fields
from importlib import resources
from pathlib import Path

import numpy as np
import torch
from omegaconf import OmegaConf, open_dict

from mosab.errors import ConfigError
from mosab.io import atomic_write


@dataclass
class Dataset:
    coarse: np.ndarray  # uint8 [M, 3, S, S]
    fine: np.ndarray
    state: np.ndarray  # float32 [M, D]
    label: np.ndarray  # int64 [M]
    goal_bin: np.ndarray  # int64 [M]: bearing bin of the closest remaining target
    seen: np.ndarray  # bool [M]: that target is on the map
    pred_episode: np.ndarray  # bool [M]
    action: np.ndarray  # float32 [M, 2]: the teacher's env command (before action_noise)
    goal_angle: np.ndarray | None = None  # float32 [M]: that target's angle (goal_polar's label; None: not kept)
    goal_dist: np.ndarray | None = None  # float32 [M]: its geodesic distance

    def __len__(self) -> int:
        return len(self.label)

    def arrays(self) -> dict[str, np.ndarray]:
        """The fields that hold data."""
        return {f.name: getattr(self, f.name) for f in fields(self) if getattr(self, f.name) is not None}

    def subset(self, mask: np.ndarray) -> "Dataset":
        return Dataset(**{k: v[mask] for k, v in self.arrays().items()})

    def __add__(self, other: "Dataset") -> "Dataset":
        both = self.arrays().keys() & other.arrays().keys()
        return Dataset(**{k: np.concatenate([getattr(self, k), getattr(other, k)]) for k in both})


def teacher_params(name: str) -> dict:
    """A registered agent's settings (``conf/agent/<name>.yaml``, without its name; {} where it has none)."""
    path = resources.files("mosab.conf") / "agent" / f"{name}.yaml"
    if not path.is_file():
        return {}
    params = OmegaConf.to_container(OmegaConf.load(str(path)))
    params.pop("name")
    return params


def teacher(cfg, task, name: str, seed: int):
    """The agent that drives the rollouts: a registered agent, or ``checkpoint`` (``cfg.checkpoint``'s)."""
    from mosab import registry

    if name == "checkpoint":
        from mosab.agents.learned import load_agent

        if cfg.get("checkpoint") is None:
            raise ConfigError("bench.predictor.behaviour=checkpoint needs checkpoint=<run dir or file>")
        return load_agent(cfg, task)
    return registry.get("agent", name)(task, seed=seed, **teacher_params(name))


def collect(cfg, steps: int, stride: int, seed: int, name: str, action_noise: float, cache: str | None = None,
            driver: str | None = None) -> Dataset:
    """Roll the teacher ``name`` on ``cfg``'s scenes for ``steps`` steps of every env, keeping
    every ``stride``-th step's observation; finished episodes restart at once.  With a
    ``driver`` (a checkpoint) that agent drives and the teacher only says what it would
    command.  With a ``cache`` folder the dataset is kept there, keyed by everything that
    makes it, and read back instead of rolled again."""
    ev = OmegaConf.create(OmegaConf.to_container(cfg, resolve=True))
    if not cache:
        return rollouts(ev, steps, stride, seed, name, action_noise, driver)
    by_checkpoint = name == "checkpoint"  # otherwise checkpoint= only adds the bench's variants B and C
    key = {k: ev.get(k) for k in ("scenes", "world", "task", "obs")}
    key.update(behaviour=name, action_noise=float(action_noise), steps=steps, stride=stride, seed=seed,
               layout=2,  # 2: with the teacher's actions (goal_angle / goal_dist since 2026-12-21, absent before)
               checkpoint=ev.get("checkpoint") if by_checkpoint else None, model=ev.model if by_checkpoint else None)
    if driver is not None:
        key.update(driver=_checkpoint_file(driver))
    digest = hashlib.sha1(json.dumps(OmegaConf.to_container(OmegaConf.create(key)), sort_keys=True,
                                     default=str).encode()).hexdigest()[:16]
    path = Path(str(cache)) / f"{ev.scenes.split}-{digest}.npz"
    if path.is_file():
        with np.load(path) as z:
            return Dataset(**{f.name: z[f.name] for f in fields(Dataset) if f.name in z})
    data = rollouts(ev, steps, stride, seed, name, action_noise, driver)
    atomic_write(path, lambda tmp: np.savez(str(tmp), **data.arrays()))
    return data


def _checkpoint_file(run: str) -> str:
    """The checkpoint file a run folder (or file) stands for, with its modification time:
    a cache key that changes when the run trains on."""
    from mosab.agents import checkpoint_io

    path = Path(checkpoint_io.of(OmegaConf.create({"checkpoint": str(run)})))
    return f"{path.resolve()}@{path.stat().st_mtime_ns}"


def rollouts(ev, steps: int, stride: int, seed: int, name: str, action_noise: float,
             driver: str | None = None) -> Dataset:
    """The dataset of :func:`collect`, rolled (``ev``: a resolved config)."""
    from mosab.task.core import build_task

    task = build_task(ev, seed=seed)
    agent = teacher(ev, task, name, seed)
    if driver is not None:
        with open_dict(ev):
            ev.checkpoint = str(driver)
        drives = teacher(ev, task, "checkpoint", seed)
    else:
        drives = agent
    rng = np.random.default_rng(seed)
    keys = ("coarse_map", "fine_map", "state", "waypoint_bin", "goal_bin", "target_seen", "goal_angle", "goal_dist")
    kept = -(-steps // stride)
    parts: dict[str, np.ndarray] = {}  # [kept, envs, ...] each, filled in place: no copy when they are joined
    task.reset(np.arange(task.num_envs))
    both = [agent] if drives is agent else [agent, drives]  # the driver's reset last: it sets the episode kind
    for a in both:
        a.reset(task, np.arange(task.num_envs))

    def keep(key: str, value, i: int) -> None:
        value = np.asarray(value)
        if key not in parts:
            parts[key] = np.empty((kept, *value.shape), value.dtype)
        parts[key][i] = value

    for t in range(steps):
        obs = task.observe()
        if t % stride == 0:
            for k in keys:
                keep(k, obs[k], t // stride)
            keep("kind", task.pred_episode, t // stride)
        actions, prediction = agent.act(task, obs if agent.needs_observation else None)
        if t % stride == 0:
            keep("command", np.asarray(actions, np.float32), t // stride)
        if drives is not agent:
            actions, prediction = drives.act(task, obs if drives.needs_observation else None)
        if action_noise > 0:
            actions = np.clip(actions + action_noise * rng.standard_normal(actions.shape), -1.0, 1.0)
        _, terminated, truncated, _ = task.step(actions, prediction)
        done = np.flatnonzero(terminated | truncated)
        if len(done):
            task.reset(done)
            for a in both:
                a.reset(task, done)
    cat = {k: v.reshape(-1, *v.shape[2:]) for k, v in parts.items()}  # step-major, as the steps were kept
    return Dataset(cat["coarse_map"], cat["fine_map"], cat["state"].astype(np.float32, copy=False),
                   cat["waypoint_bin"].astype(np.int64, copy=False), cat["goal_bin"].astype(np.int64, copy=False),
                   cat["target_seen"].astype(bool, copy=False), cat["kind"], cat["command"],
                   cat["goal_angle"].astype(np.float32, copy=False), cat["goal_dist"].astype(np.float32, copy=False))


def for_model(data: Dataset, cfg, model_cfg) -> Dataset:
    """``data`` with each sample's state laid out for ``model_cfg``: where that model's state
    ends in the target slot (``model.target_hint``) and the teacher's did not, it is
    appended, read off each sample's coarse crop as the task reads it."""
    from mosab.mapping.frontier import target_path_closeness
    from mosab.task.core import StateInputs
    from mosab.task.state import state_dim, state_dim_of

    inputs = StateInputs.of(model_cfg)
    nb, hist, cats = int(cfg.world.geodesic.num_bins), int(cfg.task.history), int(cfg.task.num_categories)
    want = state_dim_of(inputs.slots(nb, hist, cats))
    if data.state.shape[1] == want:
        return data
    if data.state.shape[1] != state_dim(nb, hist, cats):
        raise ConfigError(f"the cached dataset's states have {data.state.shape[1]} values, the model's {want}: "
                          "roll the dataset again with model.target_hint=false (a new bench.predictor.cache)")
    slot = crop_slot(data, cfg, target_path_closeness)
    return Dataset(**{**data.arrays(), "state": np.concatenate([data.state, slot], 1)})


def crop_slot(data: Dataset, cfg, closeness) -> np.ndarray:
    """float32 [M, B]: a per-bin slot (``closeness``, e.g. :func:`mosab.mapping.frontier.target_path_closeness`) read off
    each sample's coarse crop as the task reads it."""
    from mosab.mapping.palette import Palette

    nb = int(cfg.world.geodesic.num_bins)
    palette, extent = Palette.from_dict(cfg.obs.get("palette") or {}), float(cfg.obs.coarse_m)
    return np.concatenate([closeness(data.coarse[i:i + 4096], palette, extent, nb) for i in range(0, len(data), 4096)]
                          or [np.zeros((0, nb), np.float32)])


class Net(torch.nn.Module):
    """Encoder + head as one module (the head reads map features and its state slots), and
    the actor, which shares the encoder (behaviour cloning)."""

    def __init__(self, model, bf16: bool = False):
        super().__init__()
        self.bf16 = bf16  # autocast where the hardware computes bf16 (train.bf16; emulated it is ~13x slower)
        self.encoder, self.head, self.actor = model.encoder.module, model.head, model.actor
        self.action = model.action
        self.register_buffer("head_index", model.head_index, persistent=False)

    def features(self, coarse, fine):
        return self.encoder(coarse, fine).float()

    def autocast(self):
        return torch.autocast("cpu", dtype=torch.bfloat16, enabled=self.bf16)

    def forward(self, coarse, fine, state, feat=None):
        feat = self.features(coarse, fine) if feat is None else feat
        return self.head(torch.cat([feat, state[:, self.head_index]], -1)).float()

    def action_mean(self, feat, state):
        """The policy action the actor centres on for these map features and states."""
        from tensordict import TensorDict

        td = self.actor.get_dist_params(TensorDict({"map_feat": feat, "state": state}, batch_size=[len(state)]))
        return self.action.mean_action(td["loc"].float())


def new_model(cfg, data: Dataset, num_bins: int, history: int, num_categories: int):
    """``cfg``'s model for crops shaped like ``data``'s."""
    from mosab.agents.policy import build_model

    return build_model(cfg, {"coarse_map": data.coarse[:1], "fine_map": data.fine[:1]}, num_bins, history,
                       num_categories)


#: a batch's keys: the trainer's names for the crops and labels (a head's loss reads them)
_FIELDS = {"coarse_map": "coarse", "fine_map": "fine", "state": "state", "waypoint_bin": "label",
           "target_seen": "seen", "goal_angle": "goal_angle", "goal_dist": "goal_dist", "action": "action"}


def batches(data: Dataset, idx: np.ndarray, size: int, bf16: bool):
    """TensorDicts of the samples ``idx`` in that order, ``size`` at a time, the crops scaled for the
    encoders; ``index`` is each sample's place in ``data``."""
    from tensordict import TensorDict

    from mosab.agents.encoders import scale_maps

    dtype = torch.bfloat16 if bf16 else torch.float32
    held = data.arrays()
    for b in np.array_split(idx, max(1, math.ceil(len(idx) / size))):
        td = {k: torch.from_numpy(held[f][b]) for k, f in _FIELDS.items() if f in held}
        td["coarse_map"], td["fine_map"] = scale_maps(td["coarse_map"], dtype), scale_maps(td["fine_map"], dtype)
        yield TensorDict({**td, "index": torch.from_numpy(b)}, batch_size=[len(b)])


def _augmented(batch, dims: tuple[int, int, int], mode: str, gen: torch.Generator):
    """``batch`` with each sample mirrored (probability 1/2) and / or turned by a uniform number
    of quarter turns, as ``mode`` allows (:func:`mosab.agents.mirror.draw`), its labels moving
    with it; and bool [N]: the samples whose command still holds (not turned)."""
    from mosab.agents import mirror as mir

    flip, quarters = mir.draw(mode, len(batch), gen)
    out = mir.transform_batch(batch, dims, flip, quarters)
    out["action"] = torch.where(flip[:, None], mir.mirror_command(batch["action"]), batch["action"])
    out["index"] = batch["index"]
    return out, quarters == 0


def clone_mask(data: Dataset, min_linear: float) -> np.ndarray:
    """bool [M]: the samples whose commands the actor clones: all of them at ``min_linear`` 0
    (reversing ones too), else those with a linear command of at least ``min_linear``."""
    if min_linear <= 0:
        return np.ones(len(data), bool)
    return data.action[:, 0] >= min_linear


def train_supervised(net, data: Dataset, epochs: int, lr: float, seed: int, params=None, augment: str = "none",
                     dims: tuple[int, int, int] | None = None, actor_weight: float = 0.0,
                     cloned: np.ndarray | None = None) -> float:
    """The head's loss on its labels (``params``: what to train, default all).  ``augment``
    (:data:`mosab.agents.mirror.AUGMENTS`) mirrors and / or turns each sample
    (``dims=(num_bins, history, num_categories)``).  With ``actor_weight`` > 0 the actor's mean
    action also fits the teacher's (behaviour cloning: squared error in the policy's action
    space, that weight), on the samples ``cloned`` marks (bool [M], default all; see
    :func:`clone_mask`) that no quarter turn changed; a net without a head learns that alone."""
    gen = torch.Generator().manual_seed(seed)
    opt = torch.optim.Adam(list(params if params is not None else net.parameters()), lr=lr)
    net.train()
    loss = torch.zeros(())
    cloned = torch.ones(len(data), dtype=torch.bool) if cloned is None else torch.from_numpy(np.asarray(cloned, bool))
    for _ in range(epochs):
        order = torch.randperm(len(data), generator=gen).numpy()
        for b in batches(data, order, 256, net.bf16):
            holds = torch.ones(len(b), dtype=torch.bool)
            if augment != "none":
                b, holds = _augmented(b, dims, augment, gen)
            with net.autocast():
                feat = net.features(b["coarse_map"], b["fine_map"])
                logits = net(b["coarse_map"], b["fine_map"], b["state"], feat) if net.head is not None else None
            loss = net.head.loss(logits.float(), b).mean() if net.head is not None else torch.zeros(())
            if actor_weight > 0:
                target = net.action.from_env(b["action"])
                keep = (cloned[b["index"]] & holds).float()
                error = ((net.action_mean(feat, b["state"]) - target) ** 2).sum(-1)
                loss = loss + actor_weight * (error * keep).sum() / keep.sum().clamp(min=1.0)
            opt.zero_grad(set_to_none=True)
            loss.backward()
            opt.step()
    return float(loss.detach())
