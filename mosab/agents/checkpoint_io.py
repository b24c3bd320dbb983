"""Reading a checkpoint: the safe load (``torch.load(weights_only=True)``), the
run folder's file, the recorded config, and the model built from it.

Both the learned agent (evaluation) and the trainer (resume) read checkpoints,
so this lives below both; writing them and resuming a run stay in
:mod:`mosab.train.checkpoint`.
"""
from __future__ import annotations

import os
import pickle
from pathlib import Path

import torch
from omegaconf import OmegaConf

from mosab.agents.policy import SearchModel, build_model
from mosab.errors import ConfigError

CKPT_DIR = "checkpoints"  # a run folder's checkpoints
SHIPPED_DIR = "checkpoints"  # the repository's shipped agents (`mosab eval checkpoint=<name>`)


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


def shipped_dir() -> Path:
    """Where the shipped agents live: ``checkpoints/`` at the repository root, or
    ``$MOSAB_CHECKPOINTS``."""
    return Path(os.environ.get("MOSAB_CHECKPOINTS") or Path(__file__).resolve().parents[2] / SHIPPED_DIR)


def resolve(path: str | Path, prefer: str = "best") -> Path:
    """A checkpoint file from a run folder (``checkpoints/<prefer>.pt``, else latest; ``prefer``
    is ``eval.pick``: best or latest), a file, or the name of a shipped agent
    (``checkpoints/<name>.pt`` of the repository)."""
    path = Path(path).expanduser()
    if path.is_dir():
        for name in ((prefer, "latest") if prefer != "latest" else ("latest",)):
            cand = path / CKPT_DIR / f"{name}.pt"
            if cand.is_file():
                return cand
        raise ConfigError(f"run folder {str(path)!r} holds no checkpoint ({CKPT_DIR}/best.pt or latest.pt)")
    if not path.exists() and len(path.parts) == 1 and not path.suffix:  # a bare name
        shipped = shipped_dir() / f"{path.name}.pt"
        if shipped.is_file():
            return shipped
        names = sorted(f.stem for f in shipped_dir().glob("*.pt"))
        raise ConfigError(f"checkpoint={path.name!r} is neither a run folder, a file nor a shipped agent "
                          f"(shipped: {', '.join(names) or 'none'}, in {shipped_dir()})")
    return path


def of(cfg) -> Path:
    """The checkpoint file ``cfg.checkpoint`` names, a run folder's taken as ``eval.pick`` says."""
    return resolve(cfg.checkpoint, prefer=str(cfg.eval.pick))


def config(st: dict, source: str = "the checkpoint"):
    """The resolved config the checkpoint's run was trained with, as today's code reads it
    (:func:`mosab.removed.saved_config`; ``source`` names the checkpoint in its errors)."""
    from mosab.removed import saved_config

    return saved_config(OmegaConf.create(st["config"]), source)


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


def load_model(st: dict, task) -> SearchModel:
    """The checkpoint's model (built from its own config for ``task``'s observations),
    its weights loaded, in eval mode."""
    tc = task.task_cfg
    model = build_model(config(st), task.observe(), task.num_bins, tc.history, tc.num_categories)
    modules = model.modules()
    check_model(modules, st)
    modules.load_state_dict(st["model"])
    modules.eval()
    return model


def write_init(path: str | Path, model: SearchModel, meta: dict, actor: bool = False) -> Path:
    """Save a pre-trained encoder and head (where the model has one), and with ``actor`` the
    actor (behaviour cloning), as a ``model.init`` file."""
    from mosab import io

    st = {"encoder": model.encoder.state_dict(), "meta": dict(meta)}
    if model.head is not None:
        st["head"] = model.head.state_dict()
    if actor:
        st["actor"] = model.actor.state_dict()
    return io.atomic_write(Path(path), lambda p: torch.save(st, p))


def load_init(model: SearchModel, path: str | Path) -> dict:
    """Initialise ``model``'s encoder, its head and, where the file has one, its actor from a
    ``model.init`` file (a clone of ``mosab pretrain``); returns its metadata."""
    path = Path(path).expanduser()
    if not path.is_file():
        raise ConfigError(f"model.init {str(path)!r} not found; make a clone with `mosab pretrain pretrain.out={path}` "
                          f"(or set model.init=pretrain or null)")
    st = load(path)
    if "encoder" not in st or ("head" in st) != (model.head is not None):
        has = ("a head" if "head" in st else "no head") + ("" if "encoder" in st else " and no encoder")
        raise ConfigError(f"model.init {str(path)!r}: the file holds {has}, the configured model has "
                          f"{'one' if model.head is not None else 'none'}; pre-train with this model "
                          f"(`mosab pretrain` with its overrides)")
    targets = [("encoder", model.encoder)] + [(k, getattr(model, k)) for k in ("head", "actor") if k in st]
    for name, module in targets:
        have = {k: tuple(v.shape) for k, v in module.state_dict().items()}
        got = {k: tuple(v.shape) for k, v in st[name].items()}
        if have != got:
            diff = sorted(set(have) ^ set(got)) + sorted(k for k in set(have) & set(got) if have[k] != got[k])
            raise ConfigError(f"model.init {str(path)!r}: its {name} does not match the configured model "
                              f"({', '.join(diff[:4])}); pre-train with the same preset and model settings")
        module.load_state_dict(st[name])
    return dict(st.get("meta", {}))  # a file without metadata: none
