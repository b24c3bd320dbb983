"""Checkpoints: model, optimiser, curriculum, every RNG, counters and the log
position, written atomically; the last few are kept plus the best.

Envs resume at an episode boundary: after loading, every env starts a new
episode (their scenes and poses are not part of a checkpoint).
"""
from __future__ import annotations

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
        "rng": {"python": _py_state(), "numpy": np.random.get_state()[1].tolist(),
                "torch": torch.get_rng_state(), "task": task.rng.bit_generator.state,
                "world": task.world.rng.bit_generator.state},
        "counters": {"env_steps": trainer.env_steps, "updates": trainer.updates,
                     "best_score": float(trainer.best_score)},
        "logs": {"metrics": len(trainer.metrics.rows), "episodes": len(trainer.episodes.rows)},
        "config": OmegaConf.to_yaml(trainer.cfg, resolve=True),
    }


def _py_state():
    version, internal, gauss = random.getstate()
    return [version, list(internal), gauss]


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
    except Exception as err:  # a truncated or foreign file
        raise ConfigError(f"checkpoint {str(path)!r} cannot be read: {type(err).__name__}: {err}") from None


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
    """Load a checkpoint's state into a freshly built trainer."""
    check_model(trainer.modules, st)
    trainer.modules.load_state_dict(st["model"])
    trainer.optim.load_state_dict(st["optim"])
    trainer.curriculum.load_state_dict(st["curriculum"])
    rng = st["rng"]
    version, internal, gauss = rng["python"]
    random.setstate((version, tuple(internal), gauss))
    np.random.set_state(("MT19937", np.array(rng["numpy"], np.uint32), 624, 0, 0.0))
    torch.set_rng_state(rng["torch"])
    trainer.task.rng.bit_generator.state = rng["task"]
    trainer.task.world.rng.bit_generator.state = rng["world"]
    c = st["counters"]
    trainer.env_steps, trainer.updates, trainer.best_score = c["env_steps"], c["updates"], c["best_score"]
    trainer.metrics.load()
    trainer.metrics.truncate(st["logs"]["metrics"])
    trainer.episodes.load()
    trainer.episodes.truncate(st["logs"]["episodes"])
    trainer.curriculum.env_steps = trainer.env_steps
    trainer._td = None  # every env starts a new episode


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
                          "); evaluate with the checkpoint's own model/obs settings")
