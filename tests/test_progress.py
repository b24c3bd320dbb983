"""The progress bar: a carriage-return bar for one job, labelled lines for sweep jobs
that share the terminal."""
from __future__ import annotations

import pytest
from hydra.types import RunMode
from omegaconf import OmegaConf

from mosab import progress
from mosab.progress import Progress, shares_terminal


def hydra_node(mode=RunMode.MULTIRUN, n_jobs=2, num=1):
    launcher = {"_target_": "joblib"} if n_jobs == "absent" else {"n_jobs": n_jobs}
    return OmegaConf.create({"mode": mode, "launcher": launcher, "job": {"num": num}})


@pytest.mark.parametrize("hc, shared", [
    (None, False),  # not a Hydra job (a test, a library call)
    (hydra_node(mode=RunMode.RUN), False),  # one job
    (hydra_node(n_jobs="absent"), False),  # the basic launcher: one job at a time
    (hydra_node(n_jobs=1), False),
    (hydra_node(n_jobs=2), True),  # hydra/launcher=parallel
    (hydra_node(n_jobs=-1), True),  # joblib: all cores
], ids=["no hydra", "run", "basic launcher", "one worker", "two workers", "all cores"])
def test_only_sweep_jobs_that_run_at_once_share_the_terminal(hc, shared):
    assert shares_terminal(hc) is shared


def test_a_single_job_draws_one_bar_over_itself(monkeypatch, capsys):
    monkeypatch.setattr(progress, "_hydra_job", lambda: hydra_node(mode=RunMode.RUN))
    bar = Progress(4, "true", label="ours")
    assert not bar.lines
    bar.update(2, {"success": 0.5})
    bar.close()
    err = capsys.readouterr().err
    assert err.startswith("\rours [###############---------------] 2/4 ") and err.endswith(" min success 0.50  \n")
    assert err.count("\n") == 1


def test_parallel_sweep_jobs_print_labelled_lines_at_a_modest_rate(monkeypatch, capsys):
    monkeypatch.setattr(progress, "_hydra_job", lambda: hydra_node(num=1))
    monkeypatch.setattr(progress, "LINE_EVERY_S", float("inf"))  # only the first line and the last go out
    bar = Progress(4, "true", label="map_only")
    for steps in (1, 2, 3, 4):
        bar.update(steps)
    bar.close()
    lines = capsys.readouterr().err.split("\n")
    assert [line.split("] ")[1].split()[0] for line in lines[:-1]] == ["1/4", "4/4"] and lines[-1] == ""
    assert all(line.startswith("map_only [") for line in lines[:-1]) and "\r" not in "".join(lines)

    bar = Progress(4, "true")  # no label: the job number says whose line it is
    for steps in (1, 3):
        bar.update(steps)
    bar.close()  # the last update held back by the rate goes out on close
    lines = capsys.readouterr().err.split("\n")
    assert [line[:len("job 1 [")] for line in lines[:-1]] == ["job 1 ["] * 2 and " 3/4 " in lines[1]


def test_progress_off_writes_nothing_even_in_a_sweep(monkeypatch, capsys):
    monkeypatch.setattr(progress, "_hydra_job", lambda: hydra_node())
    bar = Progress(4, "false", label="ours")
    bar.update(4)
    bar.close()
    assert capsys.readouterr().err == ""
