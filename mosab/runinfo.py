"""Run metadata and seeding: what every run folder records, and the one seed."""
from __future__ import annotations

import datetime as _dt
import os
import platform
import random
import socket
import subprocess
import sys
from importlib import metadata
from pathlib import Path

import numpy as np

PACKAGES = ("mosab", "torch", "torchrl", "tensordict", "gymnasium", "hydra-core", "numpy", "numba",
            "opencv-python-headless", "pandas", "matplotlib")


def seed_everything(seed: int) -> None:
    """Seed python, numpy and torch (envs take their own generator from the same seed)."""
    random.seed(seed)
    np.random.seed(seed % 2**32)
    try:
        import torch
    except ImportError:  # torch is a dependency; tolerate its absence in tooling
        return
    torch.manual_seed(seed)


def set_threads(threads: int, torch_too: bool = True) -> None:
    """Thread counts of numba (capped at its pool) and, by default, torch: a
    sweep's parallel jobs must not oversubscribe the cores."""
    import numba

    numba.set_num_threads(max(1, min(int(threads), numba.config.NUMBA_NUM_THREADS)))
    if torch_too:
        import torch

        torch.set_num_threads(int(threads))


def git_revision(path: Path | None = None) -> dict:
    """Commit and dirty flag of the source checkout holding ``path`` (or {} when
    mosab runs from an installed wheel)."""
    cwd = Path(path or Path(__file__).resolve().parent)
    try:
        rev = subprocess.run(["git", "rev-parse", "HEAD"], cwd=cwd, capture_output=True, text=True, timeout=5)
        if rev.returncode != 0:
            return {}
        dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"], cwd=cwd,
                               capture_output=True, text=True, timeout=5)
        return {"commit": rev.stdout.strip(), "dirty": bool(dirty.stdout.strip())}
    except (OSError, subprocess.SubprocessError):
        return {}


def versions() -> dict[str, str]:
    out = {"python": platform.python_version()}
    for pkg in PACKAGES:
        try:
            out[pkg] = metadata.version(pkg)
        except metadata.PackageNotFoundError:
            pass
    return out


def cpu_model() -> str:
    """The CPU's model name (speed figures depend on it: bf16 is native on some x86 CPUs only)."""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def _bf16_native_cpu() -> bool | None:
    try:
        from mosab.precision import native_bf16
    except ImportError:  # torch absent (tooling)
        return None
    return native_bf16("cpu")


def rss_mb() -> float:
    """This process's resident memory now, in MiB (Linux's /proc; elsewhere its peak so far)."""
    try:
        pages = int(Path("/proc/self/statm").read_text().split()[1])
        return pages * os.sysconf("SC_PAGE_SIZE") / 2**20
    except (OSError, ValueError, IndexError):
        import resource

        peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss  # KiB on Linux, bytes on macOS
        return peak / (2**20 if sys.platform == "darwin" else 2**10)


def run_info(seed: int, extra: dict | None = None) -> dict:
    """The contents of ``run.json``."""
    info = {
        "argv": list(sys.argv),
        "seed": seed,
        "hostname": socket.gethostname(),
        "platform": platform.platform(),
        "cpu_count": os.cpu_count(),
        "cpu": cpu_model(),
        "bf16_native_cpu": _bf16_native_cpu(),  # train.bf16=auto follows it (mosab/precision.py)
        "start_time": _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds"),
        "git": git_revision(),
        "versions": versions(),
    }
    info.update(extra or {})
    return info
