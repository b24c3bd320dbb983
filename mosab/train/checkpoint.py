"""Checkpoints: model, optimiser, curriculum, every RNG, counters, the log
position and the exact state of every env, written atomically; the last few are
kept plus the best.

A resumed run continues exactly where the checkpoint was taken (same metrics as
an uninterrupted run on the same machine and thread count): the envs' state
(world poses and goals, semantic map codes, state history, episode specs and
counters, the task's and world's RNGs) is stored as tensors and plain values,
the pending observation is rebuilt from it, and geodesic fields are recomputed
from the scenes.  Files load with ``torch.load(weights_only=True)``.
"""
from __future__ import annotations

import pickle
import random
from pathlib import Path

import numpy as np
import torch
from omegaconf import OmegaConf

from mosab import io
from mosab.errors import ConfigError

CKPT_DIR = "checkpoints"


def state(trainer) -> dict:
    task = trainer.task
    return {
        "model": trainer.modules.state_dict(),
        "optim": trainer.optim.state_dict(),
        "curriculum": trainer.curriculum.state_dict(),
        "rng": {"python": _py_state(), "numpy": _np_state(), "torch": torch.get_rng_state()},
        "env": _tensors(task.state_dict()),
        "counters": {"env_steps": trainer.env_steps, "updates": trainer.updates,
                     "best_score": float(trainer.best_score)},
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


def load(path: Path) -> dict:
    """A checkpoint file, loaded safely (tensors and plain containers only)."""
    path = Path(path)
    if not path.is_file():
        raise ConfigError(f"checkpoint {str(path)!r} not found")
    try:
        return torch.load(path, map_location="cpu", weights_only=True)
    except pickle.UnpicklingError as err:  # it names a global: code would run on a full unpickle
        what = next((line.strip() for line in str(err).splitlines() if "GLOBAL" in line or "global" in line), "")
        raise ConfigError(f"checkpoint {str(path)!r} refused: it holds pickled objects, not only tensors and plain "
                          f"values ({what or 'weights_only load failed'}); mosab never runs code from a checkpoint, "
                          f"use one written by mosab") from None
    except Exception as err:  # a truncated or foreign file
        first = " ".join(str(err).split()).split(". ")[0]
        raise ConfigError(f"checkpoint {str(path)!r} cannot be read ({type(err).__name__}: {first}); it is truncated "
                          f"or not a mosab checkpoint, use another one (checkpoints/step_*.pt)") from None


def resolve(path: str | Path, prefer: str = "best") -> Path:
    """A checkpoint file from a run folder (``checkpoints/best.pt``, else latest) or a file."""
    path = Path(path)
    if path.is_dir():
        for name in ((prefer, "latest") if prefer != "latest" else ("latest",)):
            cand = path / CKPT_DIR / f"{name}.pt"
            if cand.is_file():
                return cand
        raise ConfigError(f"run folder {str(path)!r} holds no checkpoint ({CKPT_DIR}/best.pt or latest.pt)")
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


def check_model(modules: torch.nn.Module, st: dict) -> None:
    """Refuse a checkpoint whose architecture differs, naming the differing keys."""
    have = {k: tuple(v.shape) for k, v in modules.state_dict().items()}
    got = {k: tuple(v.shape) for k, v in st["model"].items()}
    missing = sorted(set(have) - set(got))
    extra = sorted(set(got) - set(have))
    shapes = sorted(k for k in set(have) & set(got) if have[k] != got[k])
    if missing or extra or shapes:
        parts = []
        if missing:
            parts.append(f"missing in checkpoint: {', '.join(missing[:6])}")
        if extra:
            parts.append(f"not in this model: {', '.join(extra[:6])}")
        if shapes:
            parts.append("shape differs: " + ", ".join(f"{k} {got[k]} vs {have[k]}" for k in shapes[:6]))
        raise ConfigError("checkpoint does not match the configured model (" + "; ".join(parts) +
                          "); use the checkpoint's own model/obs settings (its run's .hydra/config.yaml) "
                          "or a new run folder")
