"""A one-line progress bar on stderr, shared by training and evaluation (so that
evaluation does not import the trainer's modules).

Sweep jobs that run at once (``hydra/launcher=parallel``) write to one terminal,
where their carriage-return bars would overwrite each other on one line: there each
job prints its labelled bar as a line of its own, one every ``LINE_EVERY_S``."""
from __future__ import annotations

import os
import sys
import time

LINE_EVERY_S = 30.0  # a job sharing the terminal prints at most one line this often (and its last)


def shares_terminal(hc) -> bool:
    """Whether the Hydra job of config ``hc`` (``HydraConfig.get()``; None outside
    Hydra) is one of several sweep jobs that run at once: a launcher with ``n_jobs``
    other than 1 (joblib; -1 is all cores). The basic launcher runs one job at a time,
    and submitit's jobs write to their own log files."""
    from hydra.types import RunMode

    if hc is None or hc.get("mode") != RunMode.MULTIRUN:
        return False
    return (hc.get("launcher") or {}).get("n_jobs") not in (None, 1)


def _hydra_job():
    """This process's Hydra config, or None outside a Hydra job."""
    from hydra.core.hydra_config import HydraConfig

    return HydraConfig.get() if HydraConfig.initialized() else None


class Progress:
    """A one-line progress bar with SPS and ETA on stderr, only on a TTY outside CI
    (``train.progress=auto``), or forced on/off; one labelled line per update at a
    modest rate instead when parallel sweep jobs share the terminal."""

    def __init__(self, total: int, mode: str = "auto", start: int = 0, label: str = "", unit: str = "sps"):
        auto = sys.stderr.isatty() and os.environ.get("CI", "").lower() not in ("1", "true")
        self.on = {"auto": auto, "true": True, "false": False}.get(str(mode).lower(), auto)
        self.total, self.start, self.t0 = total, start, time.perf_counter()
        hc = _hydra_job() if self.on else None
        self.lines = shares_terminal(hc)
        if self.lines and not label:  # the lines must say whose they are
            label = f"job {hc.job.num}"
        self.label = f"{label} " if label else ""
        self.unit = unit
        self._last_line, self._pending = -float("inf"), ""  # lines mode: when the last went out, what did not

    def update(self, steps: int, row: dict | None = None) -> None:
        if not self.on:
            return
        rate = (steps - self.start) / max(time.perf_counter() - self.t0, 1e-9)
        eta = (self.total - steps) / max(rate, 1e-9)
        frac = steps / self.total
        bar = "#" * int(30 * frac) + "-" * (30 - int(30 * frac))
        success = (row or {}).get("success")
        extra = f" success {success:.2f}" if success is not None and success == success else ""  # not NaN
        text = f"{self.label}[{bar}] {steps:,}/{self.total:,} {rate:,.{1 if rate < 10 else 0}f} {self.unit} ETA {eta / 60:.1f} min{extra}"
        if not self.lines:
            sys.stderr.write(f"\r{text}  ")
        elif steps >= self.total or time.perf_counter() - self._last_line >= LINE_EVERY_S:
            sys.stderr.write(text + "\n")
            self._last_line, self._pending = time.perf_counter(), ""
        else:
            self._pending = text
        sys.stderr.flush()

    def close(self) -> None:
        if not self.on:
            return
        if not self.lines:
            sys.stderr.write("\n")
        elif self._pending:  # the last update, held back by the rate
            sys.stderr.write(self._pending + "\n")
