"""Reliability: determinism, exact resume after SIGKILL / SIGTERM, atomic outputs,
the NaN guard, bad input (one line, exit 2) and configs or checkpoints that
would run code."""
from __future__ import annotations

import csv
import os
import random
import shutil
import signal
import subprocess
import time
from pathlib import Path

import numpy as np
import pytest
import torch
from hydra import compose, initialize_config_module

from conftest import MOSAB, run_mosab
from mosab import guard, io, runinfo
from mosab.cli import main
from mosab.errors import ConfigError, TrainingDiverged
from mosab.train import checkpoint
from mosab.train.logger import CsvLog
from mosab.train.ppo import Trainer

WALL_CLOCK = {"sps", "time_collect_s", "time_update_s", "time_eval_s", "time_s", "wall_s", "rss_mb"}  # and memory
#: 8 updates of 128 env steps, a checkpoint every 2, periodic evaluations at 2, 4, 6, 8
SMOKE = ("preset=smoke", "model.init=null", "train.lr_schedule=constant", "train.threads=1", "train.total_steps=1024", "train.checkpoint_every=2",
         "eval.after_train=false", "train.progress=false")


def table(path: Path) -> list[dict]:
    """A CSV's rows without the wall-clock columns."""
    with open(path) as f:
        return [{k: v for k, v in row.items() if k not in WALL_CLOCK} for row in csv.DictReader(f)]


def same_logs(a: Path, b: Path) -> None:
    for name in ("metrics.csv", "episodes.csv"):
        ta, tb = table(a / name), table(b / name)
        assert ta == tb, f"{name} differs: {a} vs {b}"
    assert len(table(a / "metrics.csv")) == 8


def start_training(run_dir: Path) -> subprocess.Popen:
    run_dir.mkdir(parents=True)
    env = {**os.environ, "CI": "true"}
    out = open(run_dir.parent / f"{run_dir.name}.log", "w")
    return subprocess.Popen([str(MOSAB), *SMOKE, f"hydra.run.dir={run_dir}"], cwd=run_dir.parent, env=env,
                            stdout=out, stderr=subprocess.STDOUT)


def rows_written(run_dir: Path) -> int:
    path = run_dir / "metrics.csv"
    return len(table(path)) if path.is_file() else 0


def wait_until(cond, proc: subprocess.Popen, timeout: float = 300) -> None:
    t0 = time.monotonic()
    while not cond():
        assert proc.poll() is None, f"training ended early (exit {proc.returncode})"
        assert time.monotonic() - t0 < timeout, "timed out"
        time.sleep(0.02)


@pytest.fixture(scope="module")
def reference(tmp_path_factory) -> Path:
    """An uninterrupted smoke training run."""
    run_dir = tmp_path_factory.mktemp("reference") / "run"
    res = run_mosab(*SMOKE, f"hydra.run.dir={run_dir}", cwd=run_dir.parent)
    assert res.returncode == 0, res.stderr[-3000:]
    return run_dir


# -- determinism and exact resume ----------------------------------------------------

def test_sigkill_at_a_random_moment_then_resume_equals_the_uninterrupted_run(reference, tmp_path):
    """Also the determinism check across processes: the rows before the kill come from a fresh process."""
    rng = random.Random()
    rows, delay = rng.randint(2, 5), rng.uniform(0.0, 0.3)  # kill after `rows` of 8 updates + `delay` s
    run_dir = tmp_path / "run"
    proc = start_training(run_dir)
    wait_until(lambda: (run_dir / "checkpoints" / "latest.pt").is_file() and rows_written(run_dir) >= rows, proc)
    time.sleep(delay)
    assert proc.poll() is None, f"finished before the kill (rows={rows}, delay={delay:.2f})"
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    res = run_mosab("resume", str(run_dir), cwd=tmp_path)
    assert res.returncode == 0, res.stderr[-3000:]
    same_logs(reference, run_dir)


def test_sigterm_saves_a_checkpoint_exits_143_and_resumes_exactly(reference, tmp_path):
    run_dir = tmp_path / "run"
    proc = start_training(run_dir)
    wait_until(lambda: (run_dir / "checkpoints" / "latest.pt").is_file(), proc)
    proc.send_signal(signal.SIGTERM)
    assert proc.wait(timeout=300) == 143
    log = (tmp_path / "run.log").read_text().strip().splitlines()
    assert log[-1].startswith("mosab: stopped: SIGTERM: stopped after update") and "mosab resume" in log[-1]
    st = checkpoint.load(run_dir / "checkpoints" / "latest.pt")
    assert st["counters"]["updates"] == rows_written(run_dir) < 8  # saved at the stop, not at the last schedule
    res = run_mosab("resume", str(run_dir), cwd=tmp_path)
    assert res.returncode == 0, res.stderr[-3000:]
    same_logs(reference, run_dir)


def test_resume_with_a_bigger_budget_extends_a_finished_run_to_the_uninterrupted_one(reference, tmp_path):
    from omegaconf import OmegaConf

    run_dir = tmp_path / "run"
    half = [a if a != "train.total_steps=1024" else "train.total_steps=512" for a in SMOKE]
    assert run_mosab(*half, f"hydra.run.dir={run_dir}", cwd=tmp_path).returncode == 0
    assert rows_written(run_dir) == 4
    recorded = run_dir / ".hydra" / "config.yaml"
    cfg = OmegaConf.load(recorded)  # as a run folder of 68f4730 records it: removed switches at their defaults
    for key, value in (("model.history_frame", "made"), ("task.reward_distance", "signed"), ("train.head_replay", 0)):
        OmegaConf.update(cfg, key, value, force_add=True)
    OmegaConf.save(cfg, recorded)
    res = run_mosab("resume", str(run_dir), "train.total_steps=1024", cwd=tmp_path)
    assert res.returncode == 0, res.stderr[-3000:]
    same_logs(reference, run_dir)  # 4 updates, then 4 more: the 8 of the run trained to 1024 at once
    assert "total_steps: 1024" in (run_dir / ".hydra" / "config.yaml").read_text()  # later resumes and reports see it
    for bad in ("train.lr=1e-3", "train.total_steps"):  # anything else, or no value: one line, nothing written
        res = run_mosab("resume", str(run_dir), bad, cwd=tmp_path)
        assert res.returncode == 2 and "mosab resume can change only train.total_steps=..." in res.stderr
    assert rows_written(run_dir) == 8
    OmegaConf.update(cfg, "train.head_labels", "finished", force_add=True)  # a switch at another value: refused
    OmegaConf.save(cfg, recorded)
    res = run_mosab("resume", str(run_dir), cwd=tmp_path)
    assert res.returncode == 2 and res.stderr.count("\n") == 1
    assert f"run folder '{run_dir}' was trained with train.head_labels=finished, a switch removed on 2026-12-21" \
        in res.stderr


def _trainer(run_dir: Path, *overrides: str, preset: str = "smoke") -> Trainer:
    with initialize_config_module("mosab.conf", version_base="1.3"):
        cfg = compose("config", overrides=["command=train", f"preset={preset}", "train.threads=1",
                                                    "model.init=null", *overrides])  # PPO alone: the clone is test_pretrain's
    runinfo.seed_everything(int(cfg.seed))
    return Trainer(cfg, run_dir)


def test_cpu_preset_training_is_deterministic(tmp_path):
    # 2 updates of 16 x 64 env steps (the preset's 64 envs cut to 16); episodes of 100 steps so that some end
    args = ("world.num_envs=16", "train.rollout_steps=64", "train.total_steps=2048", "train.eval_every=0",
            "task.max_steps=100")
    for name in ("a", "b"):
        _trainer(tmp_path / name, *args, preset="cpu").train()
    for name in ("metrics.csv", "episodes.csv"):
        assert table(tmp_path / "a" / name) == table(tmp_path / "b" / name)
    assert len(table(tmp_path / "a" / "metrics.csv")) == 2


def test_evaluation_is_deterministic(tmp_path):
    for name in "ab":
        assert main(["eval", "agent=sgolam", "preset=smoke", f"hydra.run.dir={tmp_path / name}"]) == 0
    a, b = table(tmp_path / "a" / "episodes.csv"), table(tmp_path / "b" / "episodes.csv")
    assert a == b and len(a) == 4


def test_restored_env_state_rebuilds_the_pending_observation(tmp_path):
    tr = _trainer(tmp_path, "train.total_steps=256", "train.eval_every=0", "train.checkpoint_every=1")
    tr.train()
    st = checkpoint.load(tmp_path / "checkpoints" / "latest.pt")
    codes = st["env"]["map"]["codes"]
    assert codes.dtype == torch.uint8 and not any("field" in k for k in st["env"]["world"])
    fresh = _trainer(tmp_path / "other", "train.total_steps=256", "train.eval_every=0")
    checkpoint.restore(fresh, st)
    for key in fresh._td.keys(True, True):
        assert torch.equal(fresh._td[key], tr._td[key]), key
    assert np.array_equal(fresh.task.world.fields[fresh.task.world.goal_active],
                          tr.task.world.fields[tr.task.world.goal_active])  # recomputed, not stored


# -- atomic outputs -----------------------------------------------------------------

def _crash(p: Path, *_, **__):
    Path(p).write_bytes(b"half a file")
    raise OSError("killed mid-write")


def test_a_crash_mid_write_leaves_the_previous_file(tmp_path):
    path = io.write_text(tmp_path / "summary.json", "old")
    with pytest.raises(OSError, match="mid-write"):
        io.atomic_write(path, _crash)
    assert path.read_text() == "old" and list(tmp_path.iterdir()) == [path]


def test_a_crash_while_checkpointing_or_logging_keeps_latest_and_the_csv(tmp_path, monkeypatch):
    tr = _trainer(tmp_path, "train.total_steps=256", "train.eval_every=0", "train.checkpoint_every=1")
    tr.train()
    folder = tmp_path / "checkpoints"
    before = {p.name: p.read_bytes() for p in folder.iterdir()}
    monkeypatch.setattr(torch, "save", lambda obj, f, *a, **k: _crash(f))
    tr.env_steps += 128  # a new step file would be written first, then latest.pt
    with pytest.raises(OSError, match="mid-write"):
        checkpoint.save(tr, {"update": 3})
    assert {p.name: p.read_bytes() for p in folder.iterdir()} == before  # no partial latest, no temp files
    metrics = (tmp_path / "metrics.csv").read_bytes()
    monkeypatch.setattr(Path, "write_text", lambda self, *a, **k: _crash(self))
    with pytest.raises(OSError, match="mid-write"):
        CsvLog(tmp_path / "metrics.csv").write({"update": 3})
    assert (tmp_path / "metrics.csv").read_bytes() == metrics
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]


# -- the NaN guard ------------------------------------------------------------------

def test_a_non_finite_parameter_stops_training_and_keeps_the_last_good_checkpoint(tmp_path, monkeypatch):
    tr = _trainer(tmp_path, "train.total_steps=512", "train.eval_every=0", "train.checkpoint_every=2")
    update = Trainer.update

    def poisoned(self, batch):
        stats = update(self, batch)
        if self.updates == 2:  # the third update
            dict(self.modules.named_parameters())[name].data.fill_(float("nan"))
        return stats

    name = next(n for n, _ in tr.modules.named_parameters())
    monkeypatch.setattr(Trainer, "update", poisoned)
    with pytest.raises(TrainingDiverged) as err:
        tr.train()
    msg = str(err.value)
    assert "\n" not in msg and "update 3" in msg and f"parameter {name} is not finite" in msg and "is kept" in msg
    st = checkpoint.load(tmp_path / "checkpoints" / "latest.pt")
    assert st["counters"]["updates"] == 2 and all(v.isfinite().all() for v in st["model"].values()
                                                  if v.is_floating_point())


def test_a_non_finite_loss_is_a_one_line_cli_error(tmp_path, capsys):
    with pytest.raises(SystemExit) as exc:
        main([*SMOKE, "train.lr=1e30", f"hydra.run.dir={tmp_path}"])
    err = capsys.readouterr().err.strip().splitlines()
    assert exc.value.code == 3 and err[-1].startswith("mosab: error: training diverged in update ")
    assert "the loss is not finite" in err[-1] and "train.lr" in err[-1]


# -- bad input: one line, exit 2 --------------------------------------------------------

def _write_png(root: Path, name: str, img=None, raw: bytes | None = None) -> None:
    import cv2

    path = root / name / "layout" / "floor_trav_no_obj_0.png"
    path.parent.mkdir(parents=True)
    path.write_bytes(raw) if raw is not None else cv2.imwrite(str(path), img)


def _pngs(root: Path) -> Path:
    _write_png(root, "Corrupt_int", raw=b"\x89PNG\r\n\x1a\n but then nothing")
    _write_png(root, "Photo_int", np.random.default_rng(0).integers(0, 256, (300, 300), dtype=np.uint8))
    _write_png(root, "Mask_int", np.pad(np.ones((200, 200), np.uint8), 50))
    room = np.zeros((500, 500), np.uint8)
    room[100:350, 100:350] = 255  # 2.5 m x 2.5 m: no room for three targets 3 m apart
    _write_png(root, "Tiny_int", room)
    return root


BAD_INPUT = {
    "unknown component": (["train", "curriculum.name=nope"],
                          "unknown curriculum 'nope'; registered curriculums: constant"),
    "unknown ablation": (["train", "+ablation=nope"],
                         "Could not find 'ablation/nope'; Available options in 'ablation': "),
    "unknown group option": (["train", "encoder=nope"], "Available options in 'encoder': keypoints, nature, paper, small"),
    "not a key": (["train", "num_steps=5"], "Could not override 'num_steps'"),
    "wrong type": (["train", "train.lr=fast"], "train.lr must be a number (default 0.0001), got 'fast'"),
    "wrong kind of node": (["train", "world.robot=3"], "world.robot must be a mapping, got 3"),
    "integer wanted": (["train", "task.k_max=2.5"], "task.k_max must be an integer"),
    "out of range": (["train", "task.k_max=7"], "k_max=7 exceeds the 6 target categories; set task.k_max <= 6"),
    "negative velocity": (["train", "world.robot.max_linear_mps=-1"],
                          "robot velocities must be > 0, got robot.max_linear_mps=-1.0"),
    "train range": (["train", "train.minibatch=1"], "train.minibatch must be >= 2, got 1"),
    "missing scene root": (["eval", "agent=random", "scenes=igibson", "scenes.root=/no/such/root"],
                           "iGibson scene root '/no/such/root' does not exist; set scenes.root="),
    "missing scene": (["eval", "agent=random", "scenes=igibson", "scenes.root={pngs}", "scenes.names=[Nope_int]"],
                      "iGibson scene(s) Nope_int not found under"),
    "corrupt png": (["eval", "agent=random", "scenes=igibson", "scenes.root={pngs}", "scenes.names=[Corrupt_int]"],
                    "not a readable PNG image"),
    "non-binary png": (["eval", "agent=random", "scenes=igibson", "scenes.root={pngs}", "scenes.names=[Photo_int]"],
                       "not a binary traversability map"),
    "0/1 png": (["eval", "agent=random", "scenes=igibson", "scenes.root={pngs}", "scenes.names=[Mask_int]"],
                "a 0/1 mask; expected 0 = blocked, 255 = traversable"),
    "no room for targets": (["eval", "agent=random", "scenes=igibson", "scenes.root={pngs}", "scenes.names=[Tiny_int]",
                             "task.fixed_k=3", "task.min_target_sep_m=3"], "free space cannot hold 3 targets"),
}


@pytest.mark.parametrize("case", BAD_INPUT, ids=list(BAD_INPUT))
def test_bad_input_is_one_line_naming_the_problem_with_exit_2(case, tmp_path, capsys):
    args, expected = BAD_INPUT[case]
    args = [a.replace("{pngs}", str(tmp_path / "pngs")) for a in args]
    _pngs(tmp_path / "pngs")
    with pytest.raises(SystemExit) as exc:
        main([*args[:1], "preset=smoke", *args[1:], f"hydra.run.dir={tmp_path / 'run'}"])
    err = [line for line in capsys.readouterr().err.splitlines() if line.strip()]
    assert exc.value.code == 2 and len(err) == 1 and err[0].startswith("mosab: error: "), err
    assert expected in err[0]


def test_hydra_errors_exit_2_from_the_console_script(tmp_path):
    res = run_mosab("show", "scene", "+ablation=no_such_thing", cwd=tmp_path)
    assert res.returncode == 2 and res.stderr.count("\n") == 1 and "grid_label" in res.stderr


def test_a_checkpoint_of_another_architecture_names_the_keys(reference, tmp_path, capsys):
    (tmp_path / "checkpoints").mkdir()
    shutil.copy(reference / "checkpoints" / "latest.pt", tmp_path / "checkpoints")  # training into that folder
    with pytest.raises(SystemExit) as exc:
        main([*SMOKE, "head=none", f"hydra.run.dir={tmp_path}"])
    err = capsys.readouterr().err.strip().splitlines()
    assert exc.value.code == 2 and "not in this model: head." in err[-1] and "or a new run folder" in err[-1]


# -- configs and checkpoints that would run code ------------------------------------------

def test_mosab_never_instantiates_from_a_config():
    sources = [p for p in (Path(__file__).parents[1] / "mosab").rglob("*.py")]
    assert not [p for p in sources if "instantiate(" in p.read_text()]


def _evil_config_dir(root: Path, marker: Path) -> Path:
    (root / "ablation").mkdir(parents=True)
    (root / "ablation" / "evil.yaml").write_text(
        f"# @package _global_\nworld:\n  robot:\n    _target_: os.system\n    _args_: ['touch {marker}']\n")
    (root / "ablation" / "evil_callback.yaml").write_text(
        f"# @package _global_\nhydra:\n  callbacks:\n    evil:\n      _target_: os.system\n"
        f"      _args_: ['touch {marker}']\n")
    (root / "ablation" / "evil_logging.yaml").write_text(
        f"# @package _global_\nhydra:\n  job_logging:\n    handlers:\n      evil:\n        class: os.system\n"
        f"        command: 'touch {marker}'\n")
    return root


@pytest.mark.parametrize("arm", ["evil", "evil_callback", "evil_logging"])
def test_a_config_naming_os_system_is_refused_not_run(arm, tmp_path, capsys):
    marker = tmp_path / "pwned"
    conf = _evil_config_dir(tmp_path / "conf", marker)
    with pytest.raises(SystemExit) as exc:
        main(["show", "scene", "--config-dir", str(conf), f"+ablation={arm}", f"hydra.run.dir={tmp_path / 'run'}"])
    err = capsys.readouterr().err
    assert exc.value.code == 2 and "os.system" in err and not marker.exists()


def test_overrides_naming_os_system_are_refused(tmp_path, capsys):
    marker = tmp_path / "pwned"
    for args in (["+hydra.callbacks.evil._target_=os.system", f"+hydra.callbacks.evil._args_=[touch {marker}]"],
                 ["-m", "hydra.launcher._target_=os.system", "seed=0,1"]):
        with pytest.raises(SystemExit) as exc:
            main(["show", "scene", *args, f"hydra.run.dir={tmp_path}", f"hydra.sweep.dir={tmp_path}"])
        assert exc.value.code == 2 and "os.system" in capsys.readouterr().err and not marker.exists()
    from omegaconf import OmegaConf

    ok = {"hydra": {"callbacks": {"report": {"_target_": "mosab.report.callback.ReportCallback"}}}}
    guard.check_config(OmegaConf.create(ok))  # mosab's own callback passes


def test_a_pickle_bomb_checkpoint_is_refused(tmp_path, capsys):
    marker = tmp_path / "pwned"

    class Bomb:
        def __reduce__(self):
            return (os.system, (f"touch {marker}",))

    bomb = tmp_path / "bomb.pt"
    torch.save({"model": Bomb()}, bomb)  # pickling only records the call
    with pytest.raises(ConfigError, match="refused: it holds pickled objects.*posix.system"):
        checkpoint.load(bomb)
    with pytest.raises(SystemExit) as exc:
        main(["eval", f"checkpoint={bomb}", "preset=smoke", f"hydra.run.dir={tmp_path / 'run'}"])
    err = capsys.readouterr().err.strip().splitlines()
    assert exc.value.code == 2 and "never runs code from a checkpoint" in err[-1] and not marker.exists()


def test_signal_flag_defers_and_forwards_to_the_previous_handler():
    import os
    import signal

    from mosab.train.ppo import _SignalFlag

    seen = []
    previous = signal.signal(signal.SIGUSR2, lambda signum, frame: seen.append(signum))
    try:
        with _SignalFlag(signal.SIGTERM, signal.SIGUSR2) as flag:
            os.kill(os.getpid(), signal.SIGUSR2)  # submitit's warning before the time limit
            assert flag.received == signal.SIGUSR2 and flag.name == "SIGUSR2" and seen == []
            flag.forward()  # after the checkpoint: submitit's own handler (requeue) runs
            assert seen == [signal.SIGUSR2]
        os.kill(os.getpid(), signal.SIGUSR2)  # the previous handler is back
        assert seen == [signal.SIGUSR2, signal.SIGUSR2]
    finally:
        signal.signal(signal.SIGUSR2, previous)
