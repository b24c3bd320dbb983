"""Shared fixtures: paths, the mosab executable, and a CLI runner."""
from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
SHARED_SCENES = REPO.parent / "shared" / "scenes" / "igibson"
MOSAB = Path(sys.executable).with_name("mosab")


def run_mosab(*args: str, cwd: Path | None = None, env: dict | None = None, timeout: float = 300):
    """Run the installed ``mosab`` console script; returns the CompletedProcess."""
    full_env = {**os.environ, "CI": "true", "MPLBACKEND": "Agg", **(env or {})}
    return subprocess.run([str(MOSAB), *args], cwd=cwd, env=full_env, capture_output=True, text=True,
                          timeout=timeout)


@pytest.fixture
def mosab():
    return run_mosab


needs_igibson = pytest.mark.skipif(not SHARED_SCENES.is_dir(), reason="../shared/scenes/igibson not present")
