"""One arm of a study (the `mosab train` job): train the learned agent, then
evaluate its checkpoint (``eval.pick``: the latest by default) on the seen and unseen splits
(``eval.splits``); a non-learned agent (``agent=sgolam``) is only evaluated, and
with ``shipped=true`` so is a learned one: the shipped agent named by its arm
(``checkpoints/<arm>.pt``, :mod:`mosab.ship`).

Each evaluation lands in ``<run>/eval/<block>/`` (episodes.csv, summary.json,
figures/), which is all :mod:`mosab.report` reads besides ``metrics.csv``.
"""
from __future__ import annotations

import json
from pathlib import Path

from omegaconf import OmegaConf, open_dict

from mosab.run_folder import EVAL_DIR


def run_arm(cfg, run_dir: Path) -> dict:
    from mosab.runinfo import set_threads

    set_threads(int(cfg.train.threads))  # baseline arms too: parallel sweep jobs share the cores
    result = {"arm": str(cfg.arm)}
    if cfg.get("agent") is None and cfg.shipped:  # evaluate checkpoints/<arm>.pt instead of training
        from mosab.agents.checkpoint_io import resolve

        result["shipped"] = str(resolve(str(cfg.arm)))  # a clear error if the arm ships no agent
    elif cfg.get("agent") is None:
        from mosab.train.ppo import run as train

        result["train"] = train(cfg, run_dir)
    if bool(cfg.eval.after_train):
        result["eval"] = evaluate_splits(cfg, run_dir)
    print(json.dumps(result, sort_keys=True, default=str))
    return result


def evaluate_splits(cfg, run_dir: Path) -> dict:
    """Evaluate this arm's agent on each ``eval.splits`` block; returns block -> summary."""
    from mosab.eval.evaluate import evaluate

    splits = OmegaConf.to_container(cfg.eval.splits, resolve=True)  # a mapping: mosab/guard.py
    splits = {block: split for block, split in splits.items() if split is not None}  # null: left out
    out = {}
    for block, split in splits.items():
        ev_cfg = eval_config(cfg, run_dir, str(split))
        summary = evaluate(ev_cfg, Path(run_dir) / EVAL_DIR / str(block), quiet=True, label=f"{cfg.arm} {block}")
        out[block] = {k: summary[k] for k in ("episodes", "success_avg", "spl_avg")}
        print(f"[{cfg.arm}] {block} ({split}): {out[block]}")
    return out


def eval_config(cfg, run_dir: Path, split: str):
    """The arm's config for evaluating on ``split``: its own agent (or its
    checkpoint), ``eval.task`` over the training task. ``split`` is a split of the
    arm's scene source (``test``), or ``<source>:<split>`` for a source of
    conf/scenes/ (``igibson:train``: the paper's seen floor plans)."""
    ev = OmegaConf.create(OmegaConf.to_container(cfg, resolve=True))
    source, _, split = split.rpartition(":")
    with open_dict(ev):
        if source:
            ev.scenes = scene_source(source)
        ev.scenes.split = split
        ev.task = OmegaConf.merge(ev.task, ev.eval.task)
        if ev.get("agent") is None:  # no agent node: a learned arm
            ev.checkpoint = str(ev.arm) if ev.shipped else str(run_dir)
    return ev


def scene_source(name: str):
    """The scene config ``conf/scenes/<name>.yaml`` (as ``scenes=<name>`` would compose it)."""
    from importlib.resources import files

    return OmegaConf.load(str(files("mosab.conf") / "scenes" / f"{name}.yaml"))
