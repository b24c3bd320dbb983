"""The command line, Hydra composition from anywhere, ablations and run folders."""
from __future__ import annotations

import json
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

from conftest import REPO, run_mosab


def test_list_prints_every_kind_and_the_scene_sources():
    res = run_mosab("list")
    assert res.returncode == 0, res.stderr
    for kind in ("scene_source", "encoder", "head", "curriculum", "grad_stop", "action", "agent"):
        assert kind in res.stdout
    assert "procedural" in res.stdout and "igibson" in res.stdout


def test_unknown_command_is_a_clear_error():
    res = run_mosab("trian")
    assert res.returncode == 2
    assert "unknown command 'trian'" in res.stderr and "bench" in res.stderr


def test_pretrain_is_a_command_and_a_bad_pretrain_section_is_one_line(tmp_path):
    assert "pretrain" in run_mosab("--help").stdout
    for bad, message in (("pretrain.augment=flip", "pretrain.augment must be one of none, mirror, rot90, mirror_rot90"),
                         ("pretrain.teacher=nobody", "sgolam")):
        res = run_mosab("pretrain", "preset=smoke", bad, f"hydra.run.dir={tmp_path}/run", cwd=tmp_path)
        assert res.returncode == 2 and message in res.stderr and "Traceback" not in res.stderr, res.stderr


def test_a_command_override_that_disagrees_with_the_command_word_is_refused(tmp_path):
    # without the word, `command=bench what=predictor` used to train under the bench's name
    res = run_mosab("command=bench", "what=predictor", f"hydra.run.dir={tmp_path}/run", cwd=tmp_path)
    assert res.returncode == 2 and "mosab bench predictor" in res.stderr and "Traceback" not in res.stderr
    assert not (tmp_path / "run").exists()
    res = run_mosab("show", "scene", "what=world", "--cfg", "job", cwd=tmp_path)
    assert res.returncode == 2 and "'what=world'" in res.stderr
    res = run_mosab("show", "scene", "command=show", "what=scene", "--cfg", "job", cwd=tmp_path)  # agrees: fine
    assert res.returncode == 0, res.stderr


def test_unknown_target_lists_the_choices(tmp_path):
    res = run_mosab("bench", "wrld", f"hydra.run.dir={tmp_path}/run")
    assert res.returncode == 2
    assert "unknown benchmark 'wrld'" in res.stderr and "world" in res.stderr
    assert "Traceback" not in res.stderr


def _job_cfg(*overrides: str, cwd: Path) -> str:
    res = run_mosab("show", "scene", "--cfg", "job", *overrides, cwd=cwd)
    assert res.returncode == 0, res.stderr
    return res.stdout


def test_ablation_composes_from_another_directory(tmp_path):
    out = _job_cfg("+ablation=grid_label", cwd=tmp_path)
    assert "arm: grid_label" in out and "label: grid" in out


def test_command_line_beats_the_ablation(tmp_path):
    out = _job_cfg("+ablation=grid_label", "world.geodesic.label=sight", cwd=tmp_path)
    assert "label: sight" in out and "arm: grid_label" in out


def test_unknown_ablation_is_an_error_not_a_silent_baseline(tmp_path):
    res = run_mosab("show", "scene", "--cfg", "job", "+ablation=no_such_thing", cwd=tmp_path)
    assert res.returncode != 0
    assert "no_such_thing" in res.stderr and "grid_label" in res.stderr  # Hydra lists the options


@pytest.mark.parametrize("args, key", [(["model.history_frame=heading"], "model.history_frame"),
                                       (["+task.gt_kappa=3"], "task.gt_kappa"),
                                       (["-m", "train.head_replay=0,100"], "train.head_replay")])
def test_a_removed_switch_on_the_command_line_is_named_in_one_line(capsys, args, key):
    from mosab.cli import main

    with pytest.raises(SystemExit) as exc:
        main(["train", "preset=smoke", *args])
    err = capsys.readouterr().err.strip().splitlines()
    assert exc.value.code == 2 and len(err) == 1
    assert err[0].startswith(f"mosab: error: {key} is a switch removed on 2026-12-21 (see docs/experiments.md)")


def test_ablation_guard_rejects_an_unapplied_ablation(capsys):
    from omegaconf import OmegaConf

    from mosab.cli import _run

    with pytest.raises(SystemExit) as exc:
        _run(lambda cfg, run_dir: None, OmegaConf.create({"ablation": "no_grad_flow", "seed": 0}))
    assert exc.value.code == 2
    assert "was not applied" in capsys.readouterr().err


def test_run_folder_records_config_and_metadata(tmp_path):
    run_dir = tmp_path / "run"
    res = run_mosab("show", "scene", "scenes.num_scenes=2", "seed=3", f"hydra.run.dir={run_dir}", cwd=tmp_path)
    assert res.returncode == 0, res.stderr
    info = json.loads((run_dir / "run.json").read_text())
    assert info["seed"] == 3 and info["command"] == "show" and info["what"] == "scene"
    assert {"torch", "numpy", "hydra-core", "mosab"} <= set(info["versions"])
    assert info["git"].get("commit") or info["git"] == {}
    assert "seed=3" in info["overrides"] and info["choices"]["scenes"] == "procedural"
    assert (run_dir / ".hydra" / "config.yaml").is_file()
    pngs = list(run_dir.glob("*.png"))
    assert len(pngs) == 1 and pngs[0].stat().st_size > 1000


def test_multirun_sweeps_seeds(tmp_path):
    res = run_mosab("show", "scene", "-m", "seed=0,1", "scenes.num_scenes=1", f"hydra.sweep.dir={tmp_path}/sweep",
                    cwd=tmp_path)
    assert res.returncode == 0, res.stderr
    seeds = sorted(json.loads(p.read_text())["seed"] for p in (tmp_path / "sweep").glob("*/run.json"))
    assert seeds == [0, 1]


def test_submitit_local_launcher_runs_a_two_job_sweep(tmp_path):
    pytest.importorskip("hydra_plugins.hydra_submitit_launcher")
    res = run_mosab("show", "scene", "-m", "hydra/launcher=submitit_local", "hydra.launcher.timeout_min=5",
                    "seed=0,1", "scenes.num_scenes=1", f"hydra.sweep.dir={tmp_path}/sweep", cwd=tmp_path)
    assert res.returncode == 0, res.stderr
    assert len(list((tmp_path / "sweep").glob("*/run.json"))) == 2


def test_launcher_presets_compose(tmp_path):
    for preset, target in (("parallel", "JoblibLauncher"), ("slurm", "SlurmLauncher")):
        res = run_mosab("show", "scene", "--cfg", "hydra", f"hydra/launcher={preset}", cwd=tmp_path)
        assert res.returncode == 0, res.stderr
        assert target in res.stdout


def test_packages_list_every_subpackage():
    import tomllib

    listed = set(tomllib.loads((REPO / "pyproject.toml").read_text())["tool"]["setuptools"]["packages"])
    found = {".".join(p.parent.relative_to(REPO).parts) for p in (REPO / "mosab").rglob("__init__.py")}
    assert found <= listed, f"add to pyproject [tool.setuptools] packages: {sorted(found - listed)}"


@pytest.mark.slow
def test_wheel_install_composes_ablations_from_anywhere(tmp_path):
    wheel_dir, site = tmp_path / "wheel", tmp_path / "site"
    subprocess.run([sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation", "-q", "-w",
                    str(wheel_dir), str(REPO)], check=True, capture_output=True)
    wheel = next(wheel_dir.glob("mosab-*.whl"))
    names = zipfile.ZipFile(wheel).namelist()
    assert "mosab/conf/config.yaml" in names and "mosab/conf/ablation/grid_label.yaml" in names
    subprocess.run([sys.executable, "-m", "pip", "install", "--no-deps", "-q", "--target", str(site), str(wheel)],
                   check=True, capture_output=True)
    code = "import sys; from mosab.cli import main; sys.exit(main(['show', 'scene', '--cfg', 'job', '+ablation=grid_label']))"
    res = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, capture_output=True, text=True,
                         env={"PYTHONPATH": str(site), "PATH": "/usr/bin:/bin"})
    assert res.returncode == 0, res.stderr
    assert "arm: grid_label" in res.stdout
    # the code ran from the wheel, not from the checkout
    res = subprocess.run([sys.executable, "-c", "import mosab; print(mosab.__file__)"], cwd=tmp_path,
                         capture_output=True, text=True, env={"PYTHONPATH": str(site)})
    assert res.stdout.strip().startswith(str(site))
