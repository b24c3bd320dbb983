"""A Hydra callback: when a `mosab -m ...` study ends, write its report."""
from __future__ import annotations

from pathlib import Path

from hydra.experimental.callback import Callback


class ReportCallback(Callback):
    def on_multirun_end(self, config, **kwargs) -> None:
        if config.get("command") != "train" or not bool(config.report.auto):
            return
        from mosab.errors import MosabError
        from mosab.report.build import from_config

        sweep = Path(config.hydra.sweep.dir)
        try:
            path = from_config(config.report, [sweep], sweep.name)
        except MosabError as err:  # e.g. every job failed: say so, keep the sweep's own exit
            print(f"mosab: report not written: {err}")
            return
        print(f"report -> {path}  (regenerate: mosab report {sweep} name={path.parent.name})")
