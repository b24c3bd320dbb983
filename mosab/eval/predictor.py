"""``mosab bench predictor``: how well can the direction label be predicted, and by what?

An instrument for the prediction head, judged on fixed data rather than on each
policy's own rollouts (whose states differ from run to run):

1. log datasets from rollouts of a named behaviour (``bench.predictor.behaviour``:
   sgolam, oracle or random, with ``action_noise``; or ``checkpoint``, the learned
   agent given by ``checkpoint=``) on the train and on the test apartments: both
   crops, the state, the label, whether the target is on the map, the episode kind;
   with ``relabel=<run>`` the training data also holds that learned agent's own states,
   the behaviour's commands as their labels (DAgger, Ross et al., 2011: a clone learns
   what the behaviour would do where the clone itself drives, e.g. at walls);
2. train and score on the unseen (test) apartments:

   - **A** the configured encoder + head from scratch, supervised;
   - **B** a checkpoint's encoder, frozen, with a new head (with ``checkpoint=``);
   - **C** a checkpoint's head as it is (with ``checkpoint=``);
   - **D** baselines: the most frequent training bin, the bearing of the closest
     target when it is on the map (else the most frequent bin), and the bin of
     the target slot's nearest path (``model.target_hint``, read off the crop;
     else the most frequent bin);
   - **A_mapped_only** A trained and scored on the samples with the target on
     the map only: whether the network can read the label where it is in view;
   - **A_scratch_symmetric** (with ``augment``) A's distributions averaged over
     the symmetries it trained on (test-time augmentation); likewise
     **C_checkpoint_head_symmetric** for a head PPO trained with ``train.head_augment``.

Each reports top-1 and within-one-bin, overall and split by whether the target
is on the map.  B >> C: the head is starved; A >> B: the encoder is starved;
A ~ D: the network cannot represent the label (A_mapped_only near D's bearing
says it can, and that the mixed data teaches it something else).
"""
from __future__ import annotations

import hashlib
import json
import math
import time
from dataclasses import dataclass, fields
from importlib import resources
from pathlib import Path

import numpy as np
import torch
from omegaconf import OmegaConf, open_dict

from mosab.agents.mirror import AUGMENTS  # none | mirror | rot90 | mirror_rot90
from mosab.errors import ConfigError
from mosab.io import atomic_write

BUDGETS = {  # env steps per env (train, test), sample stride, epochs
    "tiny": (48, 24, 2, 1),
    "default": (9000, 1500, 2, 8),
    "large": (27000, 1500, 2, 8),  # 3x the training data; the test data is default's, so the two compare
}
BEHAVIOURS = ("sgolam", "oracle", "random", "checkpoint")


@dataclass
class Dataset:
    coarse: np.ndarray  # uint8 [M, 3, S, S]
    fine: np.ndarray
    state: np.ndarray  # float32 [M, D]
    label: np.ndarray  # int64 [M]
    goal_bin: np.ndarray  # int64 [M]: bearing bin of the closest remaining target
    seen: np.ndarray  # bool [M]: that target is on the map
    pred_episode: np.ndarray  # bool [M]
    action: np.ndarray  # float32 [M, 2]: the behaviour's env command (before action_noise)

    def __len__(self) -> int:
        return len(self.label)

    def subset(self, mask: np.ndarray) -> "Dataset":
        return Dataset(**{f.name: getattr(self, f.name)[mask] for f in fields(self)})

    def __add__(self, other: "Dataset") -> "Dataset":
        return Dataset(**{f.name: np.concatenate([getattr(self, f.name), getattr(other, f.name)]) for f in fields(self)})


def _behaviour(cfg, task, name: str, seed: int):
    """The agent that drives the rollouts."""
    from mosab import registry

    if name == "checkpoint":
        from mosab.agents.learned import load_agent

        if cfg.get("checkpoint") is None:
            raise ConfigError("bench.predictor.behaviour=checkpoint needs checkpoint=<run dir or file>")
        return load_agent(cfg, task)
    params = OmegaConf.to_container(OmegaConf.load(resources.files("mosab.conf") / "agent" / f"{name}.yaml"))
    params.pop("name")
    return registry.get("agent", name)(task, seed=seed, **params)


def collect(cfg, split: str, steps: int, stride: int, seed: int, driver: str | None = None) -> Dataset:
    """Roll the behaviour for ``steps`` steps of every env on ``split``, keeping every
    ``stride``-th step's observation; finished episodes restart at once.  With a
    ``driver`` (a checkpoint) that agent drives and the behaviour only says what it
    would command.  With ``bench.predictor.cache=<dir>`` a dataset is kept there, keyed
    by everything that makes it, and read back instead of rolled again."""
    p = cfg.bench.predictor
    ev = OmegaConf.create(OmegaConf.to_container(cfg, resolve=True))
    with open_dict(ev):
        ev.scenes.split = split
        if split == "train" and p.get("train_scenes") is not None:
            ev.scenes.num_scenes = int(p.train_scenes)
    if not p.get("cache"):
        return _rollouts(ev, steps, stride, seed, driver)
    by_checkpoint = str(p.behaviour) == "checkpoint"  # otherwise checkpoint= only adds variants B and C
    key = {k: ev.get(k) for k in ("scenes", "world", "task", "obs")}
    key.update(behaviour=str(p.behaviour), action_noise=float(p.action_noise), steps=steps, stride=stride, seed=seed,
               layout=2,  # 2: with the behaviour's actions
               checkpoint=ev.get("checkpoint") if by_checkpoint else None, model=ev.model if by_checkpoint else None)
    if driver is not None:
        key.update(driver=_checkpoint_file(driver))
    digest = hashlib.sha1(json.dumps(OmegaConf.to_container(OmegaConf.create(key)), sort_keys=True,
                                     default=str).encode()).hexdigest()[:16]
    path = Path(str(p.cache)) / f"{split}-{digest}.npz"
    if path.is_file():
        with np.load(path) as z:
            return Dataset(**{f.name: z[f.name] for f in fields(Dataset)})
    data = _rollouts(ev, steps, stride, seed, driver)
    atomic_write(path, lambda tmp: np.savez(str(tmp), **{f.name: getattr(data, f.name) for f in fields(Dataset)}))
    return data


def _checkpoint_file(run: str) -> str:
    """The checkpoint file a run folder (or file) stands for, with its modification time:
    a cache key that changes when the run trains on."""
    from mosab.agents import checkpoint_io

    path = Path(checkpoint_io.of(OmegaConf.create({"checkpoint": str(run)})))
    return f"{path.resolve()}@{path.stat().st_mtime_ns}"


def _rollouts(ev, steps: int, stride: int, seed: int, driver: str | None = None) -> Dataset:
    from mosab.task.core import build_task

    p = ev.bench.predictor
    task = build_task(ev, seed=seed)
    agent = _behaviour(ev, task, str(p.behaviour), seed)
    if driver is not None:
        with open_dict(ev):
            ev.checkpoint = str(driver)
        drives = _behaviour(ev, task, "checkpoint", seed)
    else:
        drives = agent
    rng = np.random.default_rng(seed)
    noise = float(p.action_noise)
    keys = ("coarse_map", "fine_map", "state", "waypoint_bin", "goal_bin", "target_seen")
    parts: dict[str, list] = {k: [] for k in keys}
    kinds, commands = [], []
    task.reset(np.arange(task.num_envs))
    both = [agent] if drives is agent else [agent, drives]  # the driver's reset last: it sets the episode kind
    for a in both:
        a.reset(task, np.arange(task.num_envs))
    for t in range(steps):
        obs = task.observe()
        if t % stride == 0:
            for k in keys:
                parts[k].append(obs[k])
            kinds.append(task.pred_episode.copy())
        actions, prediction = agent.act(task, obs if agent.needs_observation else None)
        if t % stride == 0:
            commands.append(np.asarray(actions, np.float32).copy())
        if drives is not agent:
            actions, prediction = drives.act(task, obs if drives.needs_observation else None)
        if noise > 0:
            actions = np.clip(actions + noise * rng.standard_normal(actions.shape), -1.0, 1.0)
        _, terminated, truncated, _ = task.step(actions, prediction)
        done = np.flatnonzero(terminated | truncated)
        if len(done):
            task.reset(done)
            for a in both:
                a.reset(task, done)
    cat = {k: np.concatenate(v) for k, v in parts.items()}
    return Dataset(cat["coarse_map"], cat["fine_map"], cat["state"].astype(np.float32),
                   cat["waypoint_bin"].astype(np.int64), cat["goal_bin"].astype(np.int64),
                   cat["target_seen"].astype(bool), np.concatenate(kinds), np.concatenate(commands))


def for_model(data: Dataset, cfg, model_cfg) -> Dataset:
    """``data`` with each sample's state laid out for ``model_cfg``: where that model's state
    ends in the target slot (``model.target_hint``) and the behaviour's did not, it is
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
    return Dataset(**{**{f.name: getattr(data, f.name) for f in fields(data)},
                      "state": np.concatenate([data.state, crop_slot(data, cfg, target_path_closeness)], 1)})


def crop_slot(data: Dataset, cfg, closeness) -> np.ndarray:
    """float32 [M, B]: a per-bin slot (``closeness``, e.g. the target slot's
    :func:`~mosab.mapping.frontier.target_path_closeness`) read off each sample's coarse crop as the task reads it."""
    from mosab.mapping.palette import Palette

    nb = int(cfg.world.geodesic.num_bins)
    palette, extent = Palette.from_dict(cfg.obs.get("palette") or {}), float(cfg.obs.coarse_m)
    return np.concatenate([closeness(data.coarse[i:i + 4096], palette, extent, nb) for i in range(0, len(data), 4096)]
                          or [np.zeros((0, nb), np.float32)])


def scores(pred: np.ndarray, data: Dataset, num_bins: int) -> dict:
    """top-1 and within-one-bin, overall and split by target on the map."""
    off = np.abs(((pred - data.label) + num_bins // 2) % num_bins - num_bins // 2)
    out = {}
    for name, mask in (("", np.ones(len(data), bool)), ("_target_mapped", data.seen),
                       ("_target_unmapped", ~data.seen)):
        out[f"top1{name}"] = round(float((off[mask] == 0).mean()), 4) if mask.any() else float("nan")
        out[f"within1{name}"] = round(float((off[mask] <= 1).mean()), 4) if mask.any() else float("nan")
    return out


class _Net(torch.nn.Module):
    """Encoder + head as one module (the head reads map features and its state slots);
    the actor too, for behaviour cloning, where it shares the head's encoder."""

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


def _batches(data: Dataset, idx: np.ndarray, size: int, bf16: bool):
    from mosab.agents.encoders import scale_maps

    dtype = torch.bfloat16 if bf16 else torch.float32
    for b in np.array_split(idx, max(1, math.ceil(len(idx) / size))):
        yield (scale_maps(torch.from_numpy(data.coarse[b]), dtype),
               scale_maps(torch.from_numpy(data.fine[b]), dtype),
               torch.from_numpy(data.state[b]), torch.from_numpy(data.label[b]), torch.from_numpy(data.seen[b]),
               torch.from_numpy(data.action[b]), torch.from_numpy(b))


def _predict(net, data: Dataset, features_only: bool = False) -> np.ndarray:
    net.eval()
    out = []
    with torch.no_grad(), net.autocast():
        for coarse, fine, state, *_ in _batches(data, np.arange(len(data)), 512, net.bf16):
            out.append(net.features(coarse, fine) if features_only else net(coarse, fine, state).argmax(-1))
    return torch.cat(out).float().numpy() if features_only else torch.cat(out).numpy()


def _predict_symmetric(net, data: Dataset, augment: str, dims: tuple[int, int, int]) -> np.ndarray:
    """The arg-max of the head's distributions averaged over the symmetries ``augment`` trained
    on (test-time augmentation), each turned back into the sample's own bins."""
    from mosab.agents import mirror as mir

    nb = dims[0]
    bins = torch.arange(nb)
    net.eval()
    out = []
    with torch.no_grad(), net.autocast():
        for coarse, fine, state, label, _, command, _ in _batches(data, np.arange(len(data)), 512, net.bf16):
            n, total = len(label), 0.0
            for f, q in mir.group(augment):
                flip, quarters = torch.full((n,), f), torch.full((n,), q)
                c, fi, st, _, _ = mir.transform(coarse, fine, state, label, command, dims, flip, quarters)
                where = mir.rotate_label(mir.mirror_label(bins, nb) if f else bins, nb, q)  # bin k in the view
                total = total + net(c, fi, st).float().softmax(-1)[:, where]
            out.append(total.argmax(-1))
    return torch.cat(out).numpy()


def _predict_actions(net, data: Dataset) -> np.ndarray:
    """float32 [M, 2]: the env command of the actor's mean action on each sample."""
    net.eval()
    out = []
    with torch.no_grad():
        for coarse, fine, state, *_ in _batches(data, np.arange(len(data)), 512, net.bf16):
            with net.autocast():
                feat = net.features(coarse, fine)
            out.append(net.action.to_env(net.action_mean(feat, state)))
    return torch.cat(out).numpy()


def action_scores(pred: np.ndarray, data: Dataset, prefix: str) -> dict:
    """How close an actor's commands come to the behaviour's: mean squared error per
    component, that of the behaviour's mean command (the baseline), and how often the
    turn goes the same way where the behaviour turns (|w| > 0.2)."""
    turning = np.abs(data.action[:, 1]) > 0.2
    return {f"{prefix}_mse": round(float(((pred - data.action) ** 2).mean()), 4),
            f"{prefix}_mse_mean_command": round(float(((data.action.mean(0) - data.action) ** 2).mean()), 4),
            f"{prefix}_turn_agree": round(float((np.sign(pred[turning, 1]) == np.sign(data.action[turning, 1])).mean()),
                                          4) if turning.any() else float("nan")}


def clone_mask(data: Dataset, min_linear: float) -> np.ndarray:
    """bool [M]: the samples whose commands the actor clones: all of them at ``min_linear`` 0
    (reversing ones too), else those with a linear command of at least ``min_linear``."""
    if min_linear <= 0:
        return np.ones(len(data), bool)
    return data.action[:, 0] >= min_linear


def train_supervised(net, data: Dataset, epochs: int, lr: float, seed: int, params=None, augment: str = "none",
                     dims: tuple[int, int, int] | None = None, actor_weight: float = 0.0,
                     cloned: np.ndarray | None = None) -> float:
    """Cross-entropy on the labels (``params``: what to train, default all).  ``augment``
    (:data:`AUGMENTS`) mirrors and / or turns each sample (:func:`mosab.agents.mirror.augment`;
    ``dims=(num_bins, history, num_categories)``).  With ``actor_weight`` > 0 the actor's mean
    action also fits the behaviour's (behaviour cloning: squared error in the policy's action
    space, that weight), on the samples ``cloned`` marks (bool [M], default all; see
    :func:`clone_mask`) that no quarter turn changed."""
    from mosab.agents import mirror as mir

    gen = torch.Generator().manual_seed(seed)
    opt = torch.optim.Adam(list(params if params is not None else net.parameters()), lr=lr)
    net.train()
    loss = torch.zeros(())
    cloned = torch.ones(len(data), dtype=torch.bool) if cloned is None else torch.from_numpy(np.asarray(cloned, bool))
    for _ in range(epochs):
        order = torch.randperm(len(data), generator=gen).numpy()
        for coarse, fine, state, label, seen, command, idx in _batches(data, order, 256, net.bf16):
            holds = torch.ones(len(label), dtype=torch.bool)
            if augment != "none":
                coarse, fine, state, label, command, holds = mir.augment(coarse, fine, state, label, command, dims,
                                                                         augment, gen)
            with net.autocast():
                feat = net.features(coarse, fine)
                logits = net(coarse, fine, state, feat)
            loss = net.head.loss(logits.float(), {"waypoint_bin": label, "target_seen": seen}).mean()
            if actor_weight > 0:
                target = net.action.from_env(command)
                keep = (cloned[idx] & holds).float()
                error = ((net.action_mean(feat, state) - target) ** 2).sum(-1)
                loss = loss + actor_weight * (error * keep).sum() / keep.sum().clamp(min=1.0)
            opt.zero_grad(set_to_none=True)
            loss.backward()
            opt.step()
    return float(loss.detach())


def _new_model(cfg, data: Dataset, num_bins: int, history: int, num_categories: int):
    from mosab.agents.policy import build_model

    obs = {"coarse_map": data.coarse[:1], "fine_map": data.fine[:1]}
    model = build_model(cfg, obs, num_bins, history, num_categories)
    if model.head is None:
        raise ConfigError("bench predictor needs a prediction head (head=waypoint_bins), got head=none")
    return model


def run(cfg) -> dict:
    """The benchmark: JSON-ready figures (see the module doc)."""
    from mosab.runinfo import set_threads

    p = cfg.bench.predictor
    if str(p.behaviour) not in BEHAVIOURS:
        raise ConfigError(f"bench.predictor.behaviour must be one of {', '.join(BEHAVIOURS)}, got {p.behaviour!r}")
    if str(p.budget) not in BUDGETS:
        raise ConfigError(f"bench.predictor.budget must be one of {', '.join(BUDGETS)}, got {p.budget!r}")
    augment = str(p.get("augment", "none"))
    if augment not in AUGMENTS:
        raise ConfigError(f"bench.predictor.augment must be one of {', '.join(AUGMENTS)}, got {augment!r}")
    actor_weight = float(p.get("actor_weight", 0.0) or 0.0)
    if actor_weight < 0:
        raise ConfigError(f"bench.predictor.actor_weight must be >= 0 (0: no behaviour cloning), got {actor_weight}")
    actor_min_linear = float(p.get("actor_min_linear", 0.0) or 0.0)
    if not 0 <= actor_min_linear < 1:
        raise ConfigError(f"bench.predictor.actor_min_linear must be in [0, 1) (a fraction of full speed), "
                          f"got {actor_min_linear}")
    if actor_weight > 0 and str(p.behaviour) in ("random", "checkpoint"):
        raise ConfigError(f"bench.predictor.actor_weight clones the behaviour's actions: use behaviour=sgolam or "
                          f"oracle, got {p.behaviour}")
    relabel = p.get("relabel")
    if relabel is not None and str(p.behaviour) not in ("sgolam", "oracle"):
        raise ConfigError(f"bench.predictor.relabel labels a checkpoint's states with the behaviour's commands: use "
                          f"behaviour=sgolam or oracle, got {p.behaviour}")
    if cfg.model.head.name != "waypoint_bins":
        raise ConfigError(f"bench predictor scores the 12-bin label: needs head=waypoint_bins, got {cfg.model.head.name}")
    set_threads(int(cfg.train.threads))
    from mosab.precision import use_bf16

    bf16 = use_bf16(cfg.train.bf16)
    torch.manual_seed(int(cfg.seed))
    train_steps, test_steps, stride, epochs = BUDGETS[str(p.budget)]
    epochs = int(p.epochs) if p.get("epochs") is not None else epochs
    seed = int(cfg.seed)
    t0 = time.perf_counter()
    train = collect(cfg, "train", train_steps, stride, seed)
    test = collect(cfg, "test", test_steps, stride + 1, seed + 1)  # odd stride: other phases of the episodes
    train_parts, relabel_steps = [train], 0
    if relabel is not None:  # DAgger's aggregate: the behaviour's own states and the checkpoint's
        relabel_steps = int(p.relabel_steps) if p.get("relabel_steps") is not None else train_steps
        if relabel_steps < 1:
            raise ConfigError(f"bench.predictor.relabel_steps must be >= 1 (env steps per env), got {relabel_steps}")
        train_parts.append(collect(cfg, "train", relabel_steps, stride, seed + 2, driver=str(relabel)))
    train_seen = np.concatenate([d.seen for d in train_parts])
    t_collect = time.perf_counter() - t0
    num_bins = int(cfg.world.geodesic.num_bins)
    hist, cats = int(cfg.task.history), int(cfg.task.num_categories)
    out: dict = {"what": "predictor", "behaviour": str(p.behaviour), "budget": str(p.budget),
                 "label": str(cfg.world.geodesic.label), "train_samples": len(train_seen), "test_samples": len(test),
                 "train_target_mapped_frac": round(float(train_seen.mean()), 4),
                 "test_target_mapped_frac": round(float(test.seen.mean()), 4),
                 "train_env_steps": (train_steps + relabel_steps) * int(cfg.world.num_envs), "epochs": epochs,
                 "relabel": None if relabel is None else str(relabel),
                 "relabel_env_steps": relabel_steps * int(cfg.world.num_envs),
                 "augment": str(p.get("augment", "none")), "actor_weight": actor_weight,
                 "actor_min_linear": actor_min_linear,
                 "train_scenes": int(p.train_scenes if p.get("train_scenes") is not None else cfg.scenes.num_scenes),
                 "torch_threads": int(cfg.train.threads)}  # "threads" (bench.threads) are the rollouts' numba threads

    def laid_out(model_cfg) -> tuple[Dataset, Dataset]:  # each part's states as model_cfg reads them
        parts = [for_model(d, cfg, model_cfg) for d in train_parts]
        return (parts[0] if len(parts) == 1 else parts[0] + parts[1]), for_model(test, cfg, model_cfg)

    train, test = laid_out(cfg.model)
    majority = int(np.bincount(train.label, minlength=num_bins).argmax())
    from mosab.mapping.frontier import target_path_closeness

    target = crop_slot(test, cfg, target_path_closeness)  # the way along free space to a mapped target
    variants = {"D_majority": np.full(len(test), majority),
                "D_mapped_bearing": np.where(test.seen, test.goal_bin, majority),
                "D_target_path": np.where(target.any(1), target.argmax(1), majority)}

    t1 = time.perf_counter()
    model = _new_model(cfg, train, num_bins, hist, cats)
    net = _Net(model, bf16).to(memory_format=torch.channels_last)
    dims = (num_bins, hist, cats)
    if actor_weight > 0:
        from mosab.agents.policy import FusionBody

        model.action.from_env(torch.zeros(1, 2))  # a clear error for an action that cannot be cloned
        constant = torch.from_numpy(np.flatnonzero(train.state.std(0) < 1e-6))  # e.g. SGoLAM's empty predictions
        next(m for m in model.actor.modules() if isinstance(m, FusionBody)).silence_state(constant)
        out["A_actor_silenced_inputs"] = len(constant)
    cloned = clone_mask(train, actor_min_linear)
    if actor_weight > 0:
        out["A_actor_samples_frac"] = round(float(cloned.mean()), 4)
    train_supervised(net, train, epochs, float(p.lr), seed, augment=augment, dims=dims, actor_weight=actor_weight,
                     cloned=cloned)
    if p.get("save"):
        from mosab.agents.checkpoint_io import write_init

        write_init(p.save, model, {"behaviour": str(p.behaviour), "budget": str(p.budget), "epochs": epochs,
                                   "pretrain_env_steps": out["train_env_steps"], "label": out["label"],
                                   "action_noise": float(p.action_noise), "actor_weight": actor_weight,
                                   "actor_min_linear": actor_min_linear, "relabel": out["relabel"]},
                   actor=actor_weight > 0)
        out["saved"] = str(p.save)
    if actor_weight > 0:
        out.update(action_scores(_predict_actions(net, test), test, "A_actor"))
    variants["A_scratch"] = _predict(net, test)
    if augment != "none":
        variants["A_scratch_symmetric"] = _predict_symmetric(net, test, augment, dims)
    out["A_train_top1"] = scores(_predict(net, train), train, num_bins)["top1"]
    t_a = time.perf_counter() - t1
    if train.seen.any() and test.seen.any():  # capacity: can it read the label where the target is in view?
        mapped_train, mapped_test = train.subset(train.seen), test.subset(test.seen)
        torch.manual_seed(seed)
        mapped_net = _Net(_new_model(cfg, train, num_bins, hist, cats), bf16).to(memory_format=torch.channels_last)
        train_supervised(mapped_net, mapped_train, epochs, float(p.lr), seed, augment=augment, dims=dims)
        for k, v in scores(_predict(mapped_net, mapped_test), mapped_test, num_bins).items():
            if k.endswith("_target_mapped"):
                out[f"A_mapped_only_{k}"] = v

    if cfg.get("checkpoint") is not None:
        from mosab.agents import checkpoint_io

        path = checkpoint_io.of(cfg)
        st = checkpoint_io.load(path)
        ck_cfg = checkpoint_io.config(st, f"checkpoint {str(path)!r}")
        train, test = laid_out(ck_cfg.model)
        ck = _new_model(ck_cfg, train, num_bins, hist, cats)
        ck.modules().load_state_dict(st["model"])
        ck_net = _Net(ck, bf16).to(memory_format=torch.channels_last)
        variants["C_checkpoint_head"] = _predict(ck_net, test)
        ck_augment = str(ck_cfg.train.get("head_augment", "none"))  # what its head trained on in PPO
        if ck_augment != "none":
            variants["C_checkpoint_head_symmetric"] = _predict_symmetric(ck_net, test, ck_augment, dims)
        if ck_net.actor is not None and ck.action.dim == 2:  # how close it drives to the behaviour
            out.update(action_scores(_predict_actions(ck_net, test), test, "C_checkpoint_actor"))
        # B: its encoder frozen, a new head of the same shape trained on its features
        fresh = _new_model(ck_cfg, train, num_bins, hist, cats).head
        ck_net.head = fresh
        for q in ck_net.encoder.parameters():
            q.requires_grad_(False)
        train_supervised(ck_net, train, epochs, float(p.lr), seed, params=fresh.parameters(), augment=augment,
                         dims=dims)
        variants["B_frozen_encoder"] = _predict(ck_net, test)
        out["checkpoint"] = str(cfg.checkpoint)

    for name, pred in variants.items():
        for k, v in scores(pred, test, num_bins).items():
            out[f"{name}_{k}"] = v
    best = "A_scratch"
    out.update(top1_unseen_apartments=out[f"{best}_top1"], top1_target_mapped=out[f"{best}_top1_target_mapped"],
               top1_target_unmapped=out[f"{best}_top1_target_unmapped"],
               within1_target_mapped=out[f"{best}_within1_target_mapped"],
               collect_s=round(t_collect, 1), train_a_s=round(t_a, 1), wall_s=round(time.perf_counter() - t0, 1))
    return out
