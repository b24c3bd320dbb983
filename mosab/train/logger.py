"""Training logs: CSV files rewritten atomically (the progress bar is :mod:`mosab.progress`)."""
from __future__ import annotations

import csv
import io as _io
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
