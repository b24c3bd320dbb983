"""A Hydra callback: when a `mosab -m ...` sweep ends, write its report (a
`mosab train` study) and exit non-zero if any of its jobs failed.

It runs in the launching process once every job is done, whatever the launcher
(basic, joblib, submitit): a failed job only left ``<run>/failed.json`` behind
(:func:`mosab.cli._run`), so this is where the sweep learns of it.
"""
from __future__ import annotations

import sys
from pathlib import Path

from hydra.experimental.callback import Callback


class ReportCallback(Callback):
    def on_multirun_end(self, config, **kwargs) -> None:
        sweep = Path(config.hydra.sweep.dir)
        if config.command == "train" and bool(config.report.auto):
            self._report(config, sweep)
        from mosab.report.runs import find_failed

        failed = find_failed([sweep]) if sweep.is_dir() else []
        if failed:
            for f in failed:
                print(f"mosab: error: sweep job {f.path.name} ({f.arm}, seed {f.seed}) failed: {f.error}",
                      file=sys.stderr)
            codes = {f.exit_code for f in failed}
            print(f"mosab: error: {len(failed)} sweep job(s) failed (their folders hold failed.json)", file=sys.stderr)
            sys.exit(codes.pop() if len(codes) == 1 else 1)  # SystemExit passes through Hydra's callback guard

    @staticmethod
    def _report(config, sweep: Path) -> None:
        from mosab.errors import MosabError
        from mosab.report.build import from_config

        try:
            path = from_config(config.report, [sweep], sweep.name)
        except MosabError as err:  # e.g. every job failed: say so, keep the sweep's own exit
            print(f"mosab: report not written: {err}")
            return
        print(f"report -> {path}  (regenerate: mosab report {sweep} name={path.parent.name})")
