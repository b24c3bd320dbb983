"""Run folders -> records: everything a report needs, read from CSV/JSON/YAML
files only (nothing is re-run).

A run folder is any folder holding ``run.json`` and ``.hydra/config.yaml`` (a
single run, a multirun job, a resumed run).  Training runs add
``metrics.csv``; every study arm adds ``eval/<block>/episodes.csv``; a sweep
job that failed holds ``failed.json`` instead of complete results.

A :class:`RunRecord` holds only what a report reads (the constants below), so
that a report's compact records (:mod:`mosab.report.records`) can keep all of
it whatever a run folder holds besides.
"""
from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path

import pandas as pd

from mosab.errors import ConfigError
from mosab.run_folder import EVAL_DIR, FAILED_FILE, read_config

#: metrics.csv column -> its panel in the learning curves
CURVES = {"success": "success (all training episodes)", "success_pred": "success (prediction episodes)",
          "eval_success": "periodic eval success (prediction only)", "return_mean": "return per env and update",
          "pred_acc": "prediction top-1 accuracy", "pred_acc_seen": "prediction top-1, target already mapped",
          "curriculum_p": "curriculum P(prediction episode)"}
#: what a report reads of metrics.csv: the curves against env steps, and the training time
METRIC_COLUMNS = ("env_steps", "time_collect_s", "time_update_s", *CURVES)
#: ... of each eval/<block>/summary.json (the protocol and the evaluation's minutes)
SUMMARY_KEYS = ("agent", "source", "split", "stochastic", "wall_s")
#: ... of the config an evaluation saved beside its episodes: node -> keys (its step limit and checkpoint pick)
EVAL_CONFIG_KEYS = {"task": ("max_steps",), "eval": ("pick",)}


@dataclass
class RunRecord:
    path: Path
    arm: str
    seed: int
    config: dict  # the run's composed config (run_folder.read_config: interpolations unresolved)
    info: dict  # run.json
    train: dict | None  # train_summary.json
    metrics: pd.DataFrame | None  # metrics.csv (one row per PPO update; METRIC_COLUMNS)
    evals: dict[str, pd.DataFrame] = field(default_factory=dict)  # block -> episodes.csv
    eval_summaries: dict[str, dict] = field(default_factory=dict)  # block -> summary.json (SUMMARY_KEYS)
    eval_configs: dict[str, dict] = field(default_factory=dict)  # block -> its saved config (EVAL_CONFIG_KEYS; {}: none)
    figures: dict[str, dict[int, bytes]] = field(default_factory=dict)  # block -> episode -> its final-map PNG

    @property
    def pretrain_env_steps(self) -> int | None:
        """Env steps spent on the data of its ``model.init`` (0: none; None: not recorded, an older run)."""
        value = (self.train or {}).get("pretrain_env_steps")
        return None if value is None else int(value)


@dataclass
class FailedRun:
    """A sweep job that failed (``failed.json``): listed in the report, never in its tables."""
    path: Path
    arm: str
    seed: int
    command: str | None
    error: str  # the one-line error
    exit_code: int


def find_runs(roots: list[Path]) -> list[RunRecord]:
    """Every run folder under ``roots`` that has an evaluation or training log and
    did not fail, sorted by (arm, seed, path)."""
    records = []
    for root in roots:
        root = Path(root)
        if not root.exists():
            raise ConfigError(f"report: {str(root)!r} does not exist")
        for info_file in sorted(root.rglob("run.json")):
            if (info_file.parent / FAILED_FILE).is_file():
                continue  # its partial logs would skew the tables: see find_failed
            rec = load_run(info_file.parent)
            if rec is not None and (rec.evals or rec.metrics is not None):
                records.append(rec)
    if not records:
        failed = len(find_failed(roots))
        raise ConfigError(f"report: no runs with results under {', '.join(map(str, roots))} (a run folder holds "
                          f"run.json, .hydra/config.yaml and {EVAL_DIR}/<block>/episodes.csv or metrics.csv"
                          + (f"; {failed} failed, see their {FAILED_FILE}" if failed else "") + "); "
                          "run a study first, e.g. `mosab -m +ablation=ours,map_only seed=0,1`")
    return sorted(records, key=lambda r: (r.arm, r.seed, str(r.path)))


def find_failed(roots: list[Path]) -> list[FailedRun]:
    """Every failed sweep job under ``roots``, sorted by (arm, seed, path)."""
    out = []
    for root in roots:
        for file in sorted(Path(root).rglob(FAILED_FILE)):
            rec = json.loads(file.read_text())
            config = read_config(file.parent) or {"arm": "?", "seed": 0, "command": None}  # none recorded
            out.append(FailedRun(path=file.parent, arm=str(config["arm"]), seed=int(config["seed"]),
                                 command=config["command"], error=str(rec["error"]), exit_code=int(rec["exit_code"])))
    return sorted(out, key=lambda r: (r.arm, r.seed, str(r.path)))


def eval_config(config: dict | None) -> dict:
    """What a report reads (:data:`EVAL_CONFIG_KEYS`) of the config an evaluation saved ({}: none)."""
    return {node: {k: config[node][k] for k in keys} for node, keys in EVAL_CONFIG_KEYS.items()} if config else {}


def load_run(path: Path) -> RunRecord | None:
    config = read_config(path)
    if config is None:
        return None
    info = json.loads((path / "run.json").read_text())
    if info.get("command") not in ("train", None):  # absent: a run.json older than the key
        return None  # `mosab eval/bench/show` folders are not study arms
    evals, summaries, configs, figures = {}, {}, {}, {}
    for csv in sorted((path / EVAL_DIR).glob("*/episodes.csv")):
        block = csv.parent
        evals[block.name] = pd.read_csv(csv)
        summary = json.loads((block / "summary.json").read_text()) if (block / "summary.json").is_file() else {}
        summaries[block.name] = {k: summary[k] for k in SUMMARY_KEYS if k in summary}
        configs[block.name] = eval_config(read_config(block))
        pngs = {int(p.stem.split("-")[1]): p.read_bytes() for p in sorted((block / "figures").glob("episode-*.png"))}
        if pngs:
            figures[block.name] = pngs
    metrics = pd.read_csv(path / "metrics.csv") if (path / "metrics.csv").is_file() else None
    train = path / "train_summary.json"
    return RunRecord(path=path, arm=str(config["arm"]), seed=int(config["seed"]),
                     config=config, info=info, train=json.loads(train.read_text()) if train.is_file() else None,
                     metrics=None if metrics is None else metrics[[c for c in metrics if c in METRIC_COLUMNS]],
                     evals=evals, eval_summaries=summaries, eval_configs=configs, figures=figures)


def by_arm(records: list[RunRecord]) -> dict[str, list[RunRecord]]:
    """arm -> its runs (one per seed; a repeated (arm, seed) keeps the newest run)."""
    out: dict[str, dict[int, RunRecord]] = {}
    for r in records:
        seeds = out.setdefault(r.arm, {})
        old = seeds.get(r.seed)
        if old is None or str(r.info.get("start_time", "")) >= str(old.info.get("start_time", "")):  # "": unknown
            seeds[r.seed] = r
    return {arm: [seeds[s] for s in sorted(seeds)] for arm, seeds in out.items()}
