"""`mosab export checkpoint=<run> export.format=checkpoint`: a trained agent as a shipped one.

A shipped agent is three files in the repository's ``checkpoints/`` (or
``$MOSAB_CHECKPOINTS``), named by ``export.name`` (default: the run's arm):

- ``<name>.pt``: the model weights and the resolved config of its run, nothing
  else (no optimiser, RNG or env state: it evaluates, it does not resume), read
  like any checkpoint (``torch.load(weights_only=True)``);
- ``<name>.yaml``: that config, for reading;
- ``<name>.md``: its card: the command, env steps, training time, commit and the
  success and SPL of the run's evaluations (``<run>/eval/<block>/summary.json``).

``mosab eval checkpoint=<name>`` then evaluates it on a fresh clone.
"""
from __future__ import annotations

import json
from pathlib import Path

import torch

from mosab import io
from mosab.run_folder import k_span, read_config, training_s


def ship(src: Path, ck_path: Path, st: dict, arm: str, name: str | None, out: str | None) -> dict:
    """Write the shipped agent of checkpoint ``st`` (read from ``ck_path``, of run ``src``)."""
    from mosab.agents.checkpoint_io import shipped_dir

    name = name or arm
    path = Path(out).expanduser() if out else shipped_dir() / f"{name}.pt"
    run_dir = ck_path.parent.parent if ck_path.parent.name == "checkpoints" else None
    card = card_facts(name, arm, st, run_dir)
    config = _portable(st["config"])
    slim = {"model": st["model"], "config": config, "counters": st.get("counters", {}),
            "card": json.dumps(card, sort_keys=True)}
    io.atomic_write(path, lambda p: torch.save(slim, p))
    io.write_text(path.with_suffix(".yaml"), config)
    io.write_text(path.with_suffix(".md"), card_markdown(card))
    return {"out": str(path), "format": "checkpoint", "checkpoint": str(ck_path), "name": name,
            "bytes": path.stat().st_size, "card": str(path.with_suffix(".md"))}


def _portable(config: str) -> str:
    """The run's resolved config without its maker's folders: the clone cache as the default
    spells it (a shipped agent evaluates; it never reads that cache)."""
    from omegaconf import OmegaConf

    cfg = OmegaConf.create(config)
    if OmegaConf.select(cfg, "pretrain.cache") is not None:
        cfg.pretrain.cache = "~/.cache/mosab/pretrain"
    return OmegaConf.to_yaml(cfg)


def card_facts(name: str, arm: str, st: dict, run_dir: Path | None) -> dict:
    """What the card says, from the checkpoint and, when it has one, its run folder."""
    from mosab.agents.checkpoint_io import config

    counters = st.get("counters", {})  # a checkpoint written before its counters were kept: none
    facts: dict = {"name": name, "arm": arm, "env_steps": counters.get("env_steps"), "updates": counters.get("updates")}
    if run_dir is None:
        return facts
    summary = _json(run_dir / "train_summary.json") or {}  # the pre-training stage's share of the run
    if summary.get("pretrain_env_steps"):
        facts["pretrain_env_steps"] = int(summary["pretrain_env_steps"])
        clone_s = summary.get("pretrain_clone_wall_s")
        facts["pretrain_wall_h"] = None if clone_s is None else round(float(clone_s) / 3600, 2)
    info = _json(run_dir / "run.json") or {}  # a folder without it (or a field): the card leaves that out
    argv = [a for a in info.get("argv", [])[1:] if not a.startswith(("hydra.run.dir=", "command="))]
    cfg = config(st)
    total = cfg.train.total_steps  # a run extended before a resume trains to its config's budget: say that one
    argv = [a for a in argv if not a.startswith("train.total_steps=")] + [f"train.total_steps={total}"]
    facts["command"] = "mosab " + " ".join(argv) if argv else None
    facts["commit"] = (info.get("git") or {}).get("commit")
    resumes = [_json(f) or {} for f in sorted(run_dir.glob("resume-*.json"))]
    facts["resumed"] = len(resumes)
    facts["resume_commits"] = ", ".join(str((r.get("git") or {}).get("commit")) for r in resumes) or None
    metrics = run_dir / "metrics.csv"
    if metrics.is_file():  # the training's own time (collection + updates), without periodic evaluations
        import pandas as pd

        seconds = training_s(pd.read_csv(metrics), facts["env_steps"])
        facts["train_wall_h"] = None if seconds is None else round(seconds / 3600, 2)
    facts["eval"] = {}
    for summary in sorted(run_dir.glob("eval/*/summary.json")):
        s = _json(summary)
        if s:
            facts["eval"][summary.parent.name] = {
                **{k: s.get(k) for k in ("split", "source", "episodes", "success_avg", "spl_avg", "stochastic")},
                **_protocol(summary.parent, s, _eval_max_steps(cfg))}
    return facts


def card_markdown(c: dict) -> str:
    lines = [f"# {c['name']}", "", f"A shipped mosab agent (arm `{c['arm']}`). Evaluate it with "
             f"`mosab eval checkpoint={c['name']}`.", ""]
    rows = [("pre-training: teacher env steps", c.get("pretrain_env_steps")),
            ("pre-training: time to make its clone (h)", c.get("pretrain_wall_h")),
            ("PPO env steps", c.get("env_steps")), ("PPO time (h, collection + updates)", c.get("train_wall_h")),
            ("command", f"`{c['command']}`" if c.get("command") else None),
            ("resumed", c.get("resumed")), ("commit", c.get("commit")), ("resumed at commits", c.get("resume_commits"))]
    lines += ["| | |", "|---|---|"] + [f"| {k} | {v} |" for k, v in rows if v is not None]
    evals = c.get("eval") or {}
    if evals:
        lines += ["", "| evaluation block | split | episodes | k | max steps | success (%) | SPL (%) | actions |",
                  "|---|---|---:|---|---:|---:|---:|---|"]
        for block, e in evals.items():
            pct = lambda v: "-" if v is None else f"{100 * v:.1f}"
            lines.append(f"| {block} | {e.get('source')}/{e.get('split')} | {e.get('episodes')} | "
                         f"{e.get('k') or '-'} | {e.get('max_steps') or '-'} | "
                         f"{pct(e.get('success_avg'))} | {pct(e.get('spl_avg'))} | "
                         f"{'sampled' if e.get('stochastic') else 'deterministic'} |")
    else:
        lines += ["", "Not evaluated in its run folder."]
    return "\n".join(lines) + "\n"


def _protocol(block_dir: Path, summary: dict, run_max_steps: int | None) -> dict:
    """An evaluation block's k range (from its per-k results) and step limit (from the
    resolved config the evaluation saved beside it, else the run's evaluations')."""
    ks = [k for k, v in (summary.get("success_by_k") or {}).items() if v is not None]  # None: no episode of that k
    config = read_config(block_dir)
    return {"k": k_span(ks), "max_steps": config["task"]["max_steps"] if config else run_max_steps}


def _eval_max_steps(cfg) -> int | None:
    """The step limit of a run's own evaluations: ``eval.task`` over its ``task``
    (:func:`mosab.study.eval_config`)."""
    from omegaconf import OmegaConf

    steps = OmegaConf.select(cfg, "eval.task.max_steps", default=None)
    return int(steps if steps is not None else cfg.task.max_steps)


def _json(path: Path) -> dict | None:
    try:
        return json.loads(path.read_text())
    except (OSError, ValueError):
        return None
