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


def block_config(block_dir: Path) -> dict:
    """The resolved config an evaluation block was made with: ``mosab eval`` saves it
    beside the episodes (``.hydra/config.yaml``); a study's in-process evaluation does
    not, and then this is ``{}``."""
    saved = Path(block_dir) / ".hydra" / "config.yaml"
    return (yaml.safe_load(saved.read_text()) or {}) if saved.is_file() else {}


def k_span(ks) -> str | None:
    """``"1-3"`` for the numbers of targets 1, 2, 3; ``"4"`` for one; None for none."""
    ks = sorted(int(k) for k in ks)
    return None if not ks else str(ks[0]) if ks[0] == ks[-1] else f"{ks[0]}-{ks[-1]}"
