"""A report's compact records: every run it read (each :class:`~mosab.report.runs.RunRecord`
whole) and every failed job, in four files under ``<report>/records/`` whatever the
number of runs, so that ``mosab report <report>`` rebuilds the same report once the
run folders are gone.

- ``runs.json``: per run its arm, seed, folder name, config, run.json,
  train_summary.json, its evaluations' summaries and configs, its figures' episodes
  and the columns (with dtypes) of its tables; the failed jobs; the report's note
- ``episodes.csv.gz``: every evaluation episode, keyed by ``arm``, ``seed``, ``block``
- ``metrics.csv.gz``: the training logs, keyed by ``arm``, ``seed``
- ``figures.zip``: the final-map PNGs, ``<arm>_s<seed>/<block>/episode-<n>.png``

Floats are written shortest-repr, which reads back exactly; the gzip and zip headers
hold no time, so records of the same runs are the same bytes.
"""
from __future__ import annotations

import gzip
import json
import zipfile
from pathlib import Path

import pandas as pd

from mosab import io
from mosab.errors import ConfigError
from mosab.removed import saved_config
from mosab.report.runs import FailedRun, RunRecord, eval_config

RUNS, EPISODES, METRICS, FIGURES = "runs.json", "episodes.csv.gz", "metrics.csv.gz", "figures.zip"
#: the key columns of the two tables
EPISODE_KEYS, METRIC_KEYS = ("arm", "seed", "block"), ("arm", "seed")
#: where a report keeps them: ``<report>/records/``
DIR = "records"
#: shortest-repr floats read back exactly: pandas 3's default, an option before
EXACT = {} if int(pd.__version__.split(".")[0]) >= 3 else {"float_precision": "round_trip"}


def folder(root: Path) -> Path | None:
    """The compact records ``root`` holds: ``root`` itself or its ``records/``; None for run folders."""
    for path in (Path(root), Path(root) / DIR):
        if (path / RUNS).is_file():
            return path
    return None


def write(dest: Path, runs: list[RunRecord], failed: list[FailedRun], note: str) -> Path:
    """Write the records of ``runs`` (one per (arm, seed)) and ``failed`` to ``dest``; returns ``dest``."""
    dest = Path(dest)
    episodes, metrics, figures, entries = [], [], {}, []
    for r in runs:
        key = {"arm": r.arm, "seed": r.seed}
        episodes += [_keyed(df, {**key, "block": block}) for block, df in r.evals.items()]
        metrics += [] if r.metrics is None else [_keyed(r.metrics, key)]
        figures.update({_figure(r.arm, r.seed, b, ep): png for b, pngs in r.figures.items() for ep, png in pngs.items()})
        entries.append({**key, "folder": r.path.name, "config": r.config, "info": r.info, "train": r.train,
                        "eval_summaries": r.eval_summaries, "eval_configs": r.eval_configs,
                        "figures": {b: sorted(pngs) for b, pngs in r.figures.items()},
                        "metrics": _columns(r.metrics), "evals": {b: _columns(df) for b, df in r.evals.items()}})
    _write_table(dest / EPISODES, episodes, EPISODE_KEYS)
    _write_table(dest / METRICS, metrics, METRIC_KEYS)
    io.atomic_write(dest / FIGURES, lambda p: _write_zip(p, figures))
    io.write_json(dest / RUNS, {"note": note, "runs": entries, "failed": [
        {"arm": f.arm, "seed": f.seed, "folder": f.path.name, "command": f.command, "error": f.error,
         "exit_code": f.exit_code} for f in failed]})
    return dest


def read(src: Path) -> tuple[list[RunRecord], list[FailedRun], str]:
    """The runs, failed jobs and note that :func:`write` wrote to ``src`` (each saved config
    read as :func:`~mosab.run_folder.read_config` reads a run folder's)."""
    src = Path(src)
    read_config = lambda c: saved_config(c, f"the records in {src}", keep_changed=True) if c else None  # noqa: E731
    try:
        meta = json.loads((src / RUNS).read_text())
        episodes = _read_table(src / EPISODES, EPISODE_KEYS)
        metrics = _read_table(src / METRICS, METRIC_KEYS)
        with zipfile.ZipFile(src / FIGURES) as z:
            runs = [RunRecord(
                path=src / e["folder"], arm=e["arm"], seed=e["seed"], config=read_config(e["config"]), info=e["info"],
                train=e["train"], metrics=None if e["metrics"] is None else _frame(metrics, (e["arm"], e["seed"]),
                                                                                  e["metrics"]),
                evals={b: _frame(episodes, (e["arm"], e["seed"], b), cols) for b, cols in e["evals"].items()},
                eval_summaries=e["eval_summaries"],
                eval_configs={b: eval_config(read_config(c)) for b, c in e["eval_configs"].items()},
                figures={b: {ep: z.read(_figure(e["arm"], e["seed"], b, ep)) for ep in eps}
                         for b, eps in e["figures"].items()}) for e in meta["runs"]]
        failed = [FailedRun(path=src / f["folder"], arm=f["arm"], seed=f["seed"], command=f["command"],
                            error=f["error"], exit_code=f["exit_code"]) for f in meta["failed"]]
    except (OSError, KeyError, ValueError, zipfile.BadZipFile) as err:
        raise ConfigError(f"report: {src} holds incomplete records ({type(err).__name__}: {err}); write them "
                          "again from the run folders with `mosab report <run folders> records=true`") from err
    return runs, failed, str(meta["note"])


def _keyed(df: pd.DataFrame, key: dict) -> pd.DataFrame:
    clash = sorted(set(key) & set(df.columns))
    if clash:
        raise ConfigError(f"report.records: a run's table has a column named {clash[0]!r}, a key of the "
                          "records; rename it in the run folder")
    return df.assign(**key)[[*key, *df.columns]]


def _columns(df: pd.DataFrame | None) -> list | None:
    """A table's columns and dtypes, in order (the stacked table has every run's)."""
    return None if df is None else [[c, str(t)] for c, t in df.dtypes.items()]


def _frame(groups: dict, key: tuple, columns: list) -> pd.DataFrame:
    """One run's table, as it was: its own columns, their dtypes, a fresh index."""
    names = [c for c, _ in columns]
    df = groups[key][names].reset_index(drop=True) if key in groups else pd.DataFrame(columns=names)
    return df.astype(dict(columns))


def _write_table(path: Path, frames: list[pd.DataFrame], keys: tuple) -> None:
    table = pd.concat(frames, ignore_index=True) if frames else pd.DataFrame(columns=list(keys))
    data = gzip.compress(table.to_csv(index=False).encode(), mtime=0)
    io.atomic_write(path, lambda p: p.write_bytes(data))


def _read_table(path: Path, keys: tuple) -> dict[tuple, pd.DataFrame]:
    """(arm, seed[, block]) -> its rows of a stacked table."""
    table = pd.read_csv(path, low_memory=False, dtype={"arm": str, "seed": int, "block": str}, **EXACT)
    return {k: g for k, g in table.groupby(list(keys), sort=False)}


def _figure(arm: str, seed: int, block: str, episode: int) -> str:
    return f"{arm}_s{seed}/{block}/episode-{int(episode):04d}.png"


def _write_zip(path: Path, files: dict[str, bytes]) -> None:
    with zipfile.ZipFile(path, "w", zipfile.ZIP_STORED) as z:  # PNGs are compressed already
        for name in sorted(files):
            z.writestr(zipfile.ZipInfo(name, date_time=(1980, 1, 1, 0, 0, 0)), files[name])
