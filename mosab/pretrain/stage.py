"""``mosab pretrain`` and ``model.init=pretrain``: the supervised start of a run, a stage of the pipeline.

A teacher (``pretrain.teacher``, a registered agent) drives ``pretrain.num_envs`` envs of the
training episodes for ``pretrain.steps`` steps each, its commands with Gaussian ``action_noise``;
every ``stride``-th step is kept (:mod:`mosab.pretrain.data`).  The run's model then learns
on that data for ``epochs`` epochs: the encoder and the prediction head the head's own labels,
each sample also mirrored and / or turned (``augment``), and with ``actor_weight`` the actor the
teacher's commands of at least ``actor_min_linear`` of full speed (behaviour cloning).  Without
a head (head=none) the clone is the encoder and the actor.

The clone is kept in ``pretrain.cache`` under a hash of everything that decides it (:func:`key`),
so the runs and arms that share those share one clone.  Its teacher env steps are part of the
run's budget: PPO trains on ``train.total_steps`` minus them (:mod:`mosab.train.ppo`).
"""
from __future__ import annotations

import contextlib
import hashlib
import json
import random
import shutil
import time
from pathlib import Path

import numpy as np
import torch
from omegaconf import OmegaConf, open_dict

from mosab import io
from mosab.agents.checkpoint_io import load, load_init, write_init
from mosab.errors import ConfigError

PRETRAIN = "pretrain"  # model.init=pretrain: run the stage
LAYOUT = 1  # of the clone and of what it is made from: a new one makes every clone again


def run(cfg, run_dir: Path) -> dict:
    """The ``mosab pretrain`` job: find or make the clone of the composed config; one JSON line."""
    from mosab.runinfo import set_threads

    set_threads(int(cfg.train.threads))
    made = clone(cfg)
    out = {"path": made["path"], "key": made["key"], "env_steps": made["env_steps"],
           "minutes": round(made["clone_wall_s"] / 60, 2), "cached": made["cached"]}
    print(json.dumps(out, sort_keys=True))
    return out


def initialise(model, cfg) -> dict:
    """Load ``model.init`` into ``model``: nothing (null), the stage's clone (``pretrain``: found
    in the cache or made) or a file's; returns what ``train_summary.json`` records of it."""
    init = cfg.model.init
    if init is None:
        return {"pretrain_env_steps": 0, "pretrain_wall_s": 0.0, "pretrain_clone_wall_s": 0.0,
                "pretrain_cached": False, "pretrain_key": None, "pretrain_init": None}
    made = clone(cfg) if str(init) == PRETRAIN else None
    path = made["path"] if made else str(init)
    meta = load_init(model, path)
    return {"pretrain_env_steps": int(meta.get("pretrain_env_steps", 0)),  # a file's meta: what its maker recorded
            "pretrain_wall_s": made["wall_s"] if made else 0.0, "pretrain_clone_wall_s": meta.get("wall_s"),
            "pretrain_cached": made is None or made["cached"], "pretrain_key": meta.get("key"), "pretrain_init": path}


def clone(cfg) -> dict:
    """The clone of ``cfg``: found in ``pretrain.cache`` by its :func:`key`, else made and stored
    there; also copied to ``pretrain.out``.  Returns its path, key, env steps, this call's seconds
    (0 when found), the seconds it took to make and whether it was found."""
    k, t0 = key(cfg), time.perf_counter()
    path = Path(str(cfg.pretrain.cache)).expanduser() / f"{k}.pt"
    cached = path.is_file()
    if not cached:
        model, meta = make(cfg)
        write_init(path, model, {**meta, "key": k}, actor=float(cfg.pretrain.actor_weight) > 0)
    wall = 0.0 if cached else round(time.perf_counter() - t0, 1)
    if cfg.pretrain.out is not None:
        io.atomic_write(Path(str(cfg.pretrain.out)).expanduser(), lambda tmp: shutil.copyfile(path, tmp))
    meta = load(path)["meta"]
    return {"path": str(path), "key": k, "env_steps": int(meta["pretrain_env_steps"]), "wall_s": wall,
            "clone_wall_s": float(meta["wall_s"]), "cached": cached}


def find(cfg) -> str | None:
    """The clone of ``cfg`` where the cache holds it, else None (nothing is made)."""
    path = Path(str(cfg.pretrain.cache)).expanduser() / f"{key(cfg)}.pt"
    return str(path) if path.is_file() else None


def stage_config(cfg):
    """The resolved config the stage runs on: the training episodes (``train.task`` over ``task``)
    in ``pretrain.num_envs`` envs."""
    from mosab.task.config import training_task

    ev = OmegaConf.create(OmegaConf.to_container(training_task(cfg), resolve=True))
    with open_dict(ev):
        ev.world.num_envs = int(ev.pretrain.num_envs)
    return ev


def key(cfg) -> str:
    """A hash of everything that decides the clone: the pretrain section (not where it is kept),
    the teacher's settings, the scenes, world, obs, the training task, the model's shape and
    initialisation, the precision and :data:`LAYOUT`; not PPO's settings, the curriculum, the
    gradient stopping nor the arm."""
    from mosab.precision import use_bf16
    from mosab.pretrain.data import teacher_params

    ev = stage_config(cfg)
    model = OmegaConf.to_container(ev.model)
    model.pop("init")
    for name in ("weight", "temperature"):  # PPO's weight on the head's loss, the fed-back distribution's sharpness
        model["head"].pop(name)
    what = {k: OmegaConf.to_container(ev[k]) for k in ("scenes", "world", "obs", "task")}
    what.update(pretrain={k: v for k, v in OmegaConf.to_container(ev.pretrain).items() if k not in ("cache", "out")},
                teacher=teacher_params(str(ev.pretrain.teacher)), model=model, bf16=use_bf16(ev.train.bf16),
                layout=LAYOUT)
    return hashlib.sha1(json.dumps(what, sort_keys=True, default=str).encode()).hexdigest()[:16]


def make(cfg):
    """The clone of ``cfg``, trained (see the module doc): its model and the metadata its file records."""
    from mosab.agents.policy import FusionBody
    from mosab.precision import use_bf16
    from mosab.pretrain import data as td

    ev = stage_config(cfg)
    p, t0 = ev.pretrain, time.perf_counter()
    nb, hist, cats = int(ev.world.geodesic.num_bins), int(ev.task.history), int(ev.task.num_categories)
    actor_weight, seed = float(p.actor_weight), int(p.seed)
    with _seeded(seed):
        data = td.collect(ev, int(p.steps), int(p.stride), seed, str(p.teacher), float(p.action_noise))
        data = td.for_model(data, ev, ev.model)
        model = td.new_model(ev, data, nb, hist, cats)
        net = td.Net(model, use_bf16(ev.train.bf16)).to(memory_format=torch.channels_last)
        if actor_weight > 0:
            model.action.from_env(torch.zeros(1, 2))  # a clear error for an action that cannot be cloned
            constant = torch.from_numpy(np.flatnonzero(data.state.std(0) < 1e-6))  # e.g. SGoLAM's empty predictions
            next(m for m in model.actor.modules() if isinstance(m, FusionBody)).silence_state(constant)
        td.train_supervised(net, data, int(p.epochs), float(p.lr), seed, augment=str(p.augment), dims=(nb, hist, cats),
                            actor_weight=actor_weight, cloned=td.clone_mask(data, float(p.actor_min_linear)))
    meta = {"pretrain": {k: v for k, v in OmegaConf.to_container(p).items() if k not in ("cache", "out")},
            "pretrain_env_steps": int(p.steps) * int(p.num_envs), "samples": len(data),
            "label": str(ev.world.geodesic.label), "head": str(ev.model.head.name),
            "wall_s": round(time.perf_counter() - t0, 1)}
    return model, meta


@contextlib.contextmanager
def _seeded(seed: int):
    """python's, numpy's and torch's global RNGs seeded with ``seed`` inside and restored after:
    a clone is the same wherever it is made, and a run that makes one goes on as one that found it."""
    from mosab.runinfo import seed_everything

    py, npy = random.getstate(), np.random.get_state()
    with torch.random.fork_rng():
        seed_everything(seed)
        try:
            yield
        finally:
            random.setstate(py)
            np.random.set_state(npy)
