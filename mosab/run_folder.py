"""Names inside a run folder that the jobs write and :mod:`mosab.report` reads,
kept in a module of their own so that reading run folders never imports the
study or the trainer."""
from __future__ import annotations

from pathlib import Path

import yaml

#: ``<run>/eval/<block>/``: each evaluation block's episodes.csv, summary.json, figures/
EVAL_DIR = "eval"
#: ``<run>/failed.json``: a sweep job that failed (its one-line error and exit code)
FAILED_FILE = "failed.json"


def read_config(folder: Path) -> dict | None:
    """The config a job saved in ``folder`` (``.hydra/config.yaml``) as today's code reads it
    (:func:`mosab.removed.saved_config`; removed switches are kept, to be shown), or None
    where it saved none: an evaluation block's is there when ``mosab eval`` made it, not
    when a study's in-process evaluation did."""
    from mosab.removed import saved_config

    saved = Path(folder) / ".hydra" / "config.yaml"
    tree = yaml.safe_load(saved.read_text()) if saved.is_file() else None
    return saved_config(tree, f"the config of {str(folder)!r}", keep_changed=True) if tree else None


def training_s(metrics, up_to_env_steps: int | None = None) -> float | None:
    """Seconds of collection + updates in a run's ``metrics.csv`` (a DataFrame), over every
    sitting of a resumed run, periodic evaluations left out; None without those columns."""
    if metrics is None or not {"time_collect_s", "time_update_s"} <= set(metrics.columns):
        return None
    if up_to_env_steps is not None:
        metrics = metrics[metrics["env_steps"] <= up_to_env_steps]
    return float((metrics["time_collect_s"] + metrics["time_update_s"]).sum())


def k_span(ks) -> str | None:
    """``"1-3"`` for the numbers of targets 1, 2, 3; ``"4"`` for one; None for none."""
    ks = sorted(int(k) for k in ks)
    return None if not ks else str(ks[0]) if ks[0] == ks[-1] else f"{ks[0]}-{ks[-1]}"
