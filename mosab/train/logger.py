"""Training logs: CSV files rewritten atomically, and a progress bar."""
from __future__ import annotations

import csv
import io as _io
import os
import sys
import time
from pathlib import Path

from mosab import io


class CsvLog:
    """Rows with possibly varying columns (e.g. evaluation every few updates),
    kept in memory and rewritten atomically, so the file is never truncated."""

    def __init__(self, path: Path):
        self.path, self.rows, self.columns = Path(path), [], []

    def write(self, row: dict) -> None:
        self.rows.append(row)
        self.columns += [k for k in row if k not in self.columns]
        self.flush()

    def flush(self) -> None:
        buf = _io.StringIO()
        writer = csv.DictWriter(buf, fieldnames=self.columns, extrasaction="ignore")
        writer.writeheader()
        writer.writerows(self.rows)
        io.write_text(self.path, buf.getvalue())

    def truncate(self, count: int) -> None:
        """Keep the first ``count`` rows (resume from a checkpoint written then)."""
        self.rows = self.rows[:count]
        self.flush()

    def load(self) -> None:
        if self.path.is_file():
            with self.path.open() as f:
                reader = csv.DictReader(f)
                self.columns = list(reader.fieldnames or [])
                self.rows = [dict(r) for r in reader]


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
