"""Shared fixtures: paths, the mosab executable, and a CLI runner."""
from __future__ import annotations

import os
import subprocess
import sys
import tempfile
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
SHARED_SCENES = REPO.parent / "shared" / "scenes" / "igibson"
MOSAB = Path(sys.executable).with_name("mosab")
# the clones the pre-training stage makes (model.init=pretrain, the method) stay out of ~/.cache:
# one folder per test process, shared by its tests and the commands they run
os.environ.setdefault("MOSAB_CACHE", tempfile.mkdtemp(prefix="mosab-test-cache-"))


def run_mosab(*args: str, cwd: Path | None = None, env: dict | None = None, timeout: float = 300):
    """Run the installed ``mosab`` console script; returns the CompletedProcess."""
    full_env = {**os.environ, "CI": "true", "MPLBACKEND": "Agg", **(env or {})}
    return subprocess.run([str(MOSAB), *args], cwd=cwd, env=full_env, capture_output=True, text=True,
                          timeout=timeout)


@pytest.fixture
def mosab():
    return run_mosab


needs_igibson = pytest.mark.skipif(not SHARED_SCENES.is_dir(), reason="../shared/scenes/igibson not present")


def crops_dataset(coarse):
    """A predictor-benchmark dataset of these coarse crops: blank fine crops, a state of ones
    without hint slots, every label and flag zero (what `for_model` reads off the crops)."""
    import numpy as np

    from mosab.eval.predictor import Dataset
    from mosab.task.state import state_dim

    m = len(coarse)
    return Dataset(coarse, np.zeros((m, 3, 48, 48), np.uint8), np.ones((m, state_dim()), np.float32),
                   np.zeros(m, np.int64), np.zeros(m, np.int64), np.zeros(m, bool), np.zeros(m, bool),
                   np.zeros((m, 2), np.float32))


def job_config(*overrides: str, command: str = "train"):
    """The config a job of these overrides composes."""
    from hydra import compose, initialize_config_module

    with initialize_config_module("mosab.conf", version_base="1.3"):
        return compose("config", overrides=[f"command={command}", *overrides])


def config_error(*overrides: str, command: str = "train") -> str:
    """The one-line error with which mosab/guard.py refuses that job when it starts."""
    from mosab import guard
    from mosab.errors import MosabError

    try:
        guard.check_types(job_config(*overrides, command=command))
    except MosabError as err:
        return str(err)
    raise AssertionError(f"mosab/guard.py let {' '.join(overrides)} start")
