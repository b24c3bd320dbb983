"""A one-line progress bar on stderr, shared by training and evaluation (so that
evaluation does not import the trainer's modules)."""
from __future__ import annotations

import os
import sys
import time


class Progress:
    """A one-line progress bar with SPS and ETA on stderr, only on a TTY outside CI
    (``train.progress=auto``), or forced on/off."""

    def __init__(self, total: int, mode: str = "auto", start: int = 0, label: str = "", unit: str = "sps"):
        auto = sys.stderr.isatty() and os.environ.get("CI", "").lower() not in ("1", "true")
        self.on = {"auto": auto, "true": True, "false": False}.get(str(mode).lower(), auto)
        self.total, self.start, self.t0 = total, start, time.perf_counter()
        self.label = f"{label} " if label else ""  # parallel sweep jobs share one terminal
        self.unit = unit

    def update(self, steps: int, row: dict | None = None) -> None:
        if not self.on:
            return
        rate = (steps - self.start) / max(time.perf_counter() - self.t0, 1e-9)
        eta = (self.total - steps) / max(rate, 1e-9)
        frac = steps / self.total
        bar = "#" * int(30 * frac) + "-" * (30 - int(30 * frac))
        success = (row or {}).get("success")
        extra = f" success {success:.2f}" if success is not None and success == success else ""  # not NaN
        sys.stderr.write(f"\r{self.label}[{bar}] {steps:,}/{self.total:,} {rate:,.{1 if rate < 10 else 0}f} {self.unit} ETA {eta / 60:.1f} min{extra}  ")
        sys.stderr.flush()

    def close(self) -> None:
        if self.on:
            sys.stderr.write("\n")
