"""Checkpoints: model, optimiser, curriculum, every RNG, counters, the log
position and the exact state of every env, written atomically; the last few are
kept plus the best.

A resumed run continues exactly where the checkpoint was taken (same metrics as
an uninterrupted run on the same machine and thread count): the envs' state
(world poses and goals, semantic map codes, state history, episode specs and
counters, the task's and world's RNGs) is stored as tensors and plain values,
the pending observation is rebuilt from it, and geodesic fields are recomputed
from the scenes.  Files load with ``torch.load(weights_only=True)``
(:mod:`mosab.agents.checkpoint_io`).
"""
from __future__ import annotations

import random
from pathlib import Path

import numpy as np
import torch
from omegaconf import OmegaConf

from mosab import io
# reading a checkpoint is shared with the learned agent (evaluation), so it lives below both
from mosab.agents.checkpoint_io import CKPT_DIR, check_model, load
from mosab.errors import ConfigError


def state(trainer) -> dict:
    task = trainer.task
    return {
        "model": trainer.modules.state_dict(),
        "optim": trainer.optim.state_dict(),
        "curriculum": trainer.curriculum.state_dict(),
        "rng": {"python": _py_state(), "numpy": _np_state(), "torch": torch.get_rng_state()},
        "env": _tensors(task.state_dict()),
        "counters": {"env_steps": trainer.env_steps, "updates": trainer.updates,
                     "best_score": float(trainer.best_score), "wall_s": trainer.wall_s()},
        "pretrain": dict(trainer.pretrain),  # how the run started: a resume finds the clone it made in the cache
        "logs": {"metrics": len(trainer.metrics.rows), "episodes": len(trainer.episodes.rows)},
        "config": OmegaConf.to_yaml(trainer.cfg, resolve=True),
    }


def _py_state():
    version, internal, gauss = random.getstate()
    return [version, list(internal), gauss]


def _np_state():
    name, keys, pos, has_gauss, gauss = np.random.get_state()
    return [name, keys.tolist(), int(pos), int(has_gauss), float(gauss)]


def _tensors(obj):
    """numpy arrays -> tensors, recursively (``weights_only`` refuses numpy objects)."""
    if isinstance(obj, np.ndarray):
        return torch.from_numpy(obj.copy())
    if isinstance(obj, dict):
        return {k: _tensors(v) for k, v in obj.items()}
    if isinstance(obj, list):
        return [_tensors(v) for v in obj]
    return obj


def _arrays(obj):
    """The inverse of :func:`_tensors`."""
    if isinstance(obj, torch.Tensor):
        return obj.numpy()
    if isinstance(obj, dict):
        return {k: _arrays(v) for k, v in obj.items()}
    if isinstance(obj, list):
        return [_arrays(v) for v in obj]
    return obj


def save(trainer, row: dict, best: bool = False) -> Path:
    folder = trainer.run_dir / CKPT_DIR
    st = state(trainer)
    st["row"] = {k: v for k, v in row.items() if isinstance(v, (int, float, str, bool))}
    write = lambda path: io.atomic_write(path, lambda p: torch.save(st, p))  # noqa: E731
    if best:
        return write(folder / "best.pt")
    path = write(folder / f"step_{trainer.env_steps:010d}.pt")
    write(folder / "latest.pt")
    keep = int(trainer.cfg.train.keep_checkpoints)
    for old in sorted(folder.glob("step_*.pt"))[:-keep] if keep > 0 else []:
        old.unlink(missing_ok=True)
    return path


def restore(trainer, st: dict) -> None:
    """Load a checkpoint's state into a freshly built trainer (the logs are
    truncated last, once everything else has loaded)."""
    check_model(trainer.modules, st)
    if "env" not in st:
        raise ConfigError("checkpoint predates exact resume (it holds no env state); start a new run folder")
    try:
        trainer.task.load_state_dict(_arrays(st["env"]))
    except (ValueError, KeyError, IndexError) as err:  # envs, scenes or history of another config
        raise ConfigError(f"checkpoint's env state does not fit this config ({err}); use the run's own config "
                          f"(`mosab resume <run_dir>`) or a new run folder") from None
    trainer._td = trainer.env.current()  # the observation the next rollout starts from
    trainer.modules.load_state_dict(st["model"])
    trainer.optim.load_state_dict(st["optim"])
    trainer.curriculum.load_state_dict(st["curriculum"])
    rng = st["rng"]
    version, internal, gauss = rng["python"]
    random.setstate((version, tuple(internal), gauss))
    name, keys, pos, has_gauss, gauss = rng["numpy"]
    np.random.set_state((name, np.array(keys, np.uint32), pos, has_gauss, gauss))
    torch.set_rng_state(rng["torch"])
    c = st["counters"]
    trainer.env_steps, trainer.updates, trainer.best_score = c["env_steps"], c["updates"], c["best_score"]
    trainer.wall_s_before = c.get("wall_s", 0.0)  # earlier sittings (absent from checkpoints before it was kept)
    trainer.pretrain.update(st.get("pretrain", {}))  # the first sitting's start (absent before 2026-12-21)
    trainer.curriculum.env_steps = trainer.env_steps
    trainer.metrics.load()
    trainer.metrics.truncate(st["logs"]["metrics"])
    trainer.episodes.load()
    trainer.episodes.truncate(st["logs"]["episodes"])


def maybe_resume(trainer) -> bool:
    latest = trainer.run_dir / CKPT_DIR / "latest.pt"
    if not latest.is_file():
        return False
    restore(trainer, load(latest))
    return True
