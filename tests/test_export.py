"""`mosab export`: a standalone torch.export program that acts like the learned agent."""
from __future__ import annotations

import json
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import torch
from hydra import compose, initialize_config_module
from omegaconf import OmegaConf

from conftest import config_error, job_config, run_mosab
from mosab import export
from mosab.agents import checkpoint_io
from mosab.agents.learned import LearnedAgent
from mosab.task.core import StateInputs, build_task
from mosab.task.state import slots

SCALE, TEMPERATURE = 0.55, 0.1
INPUTS = ("coarse_map", "fine_map", "state")

#: run in a fresh interpreter that imports torch and nothing of mosab, torchrl or tensordict
LOAD_WITH_TORCH_ONLY = r"""
import json, sys
import numpy as np, torch
program, inputs, outputs = sys.argv[1:]
extra = {"mosab.json": ""}
policy = torch.export.load(program, extra_files=extra).module()
x = np.load(inputs)
args = [torch.from_numpy(x[k]) for k in ("coarse_map", "fine_map", "state")]
with torch.no_grad():
    action, prediction = policy(*args)
    one = policy(*(a[:1] for a in args))  # the batch dimension is dynamic, 1 included
loaded = sorted(m for m in sys.modules if m.split(".")[0] in ("mosab", "torchrl", "tensordict"))
np.savez(outputs, action=action.numpy(), prediction=prediction.numpy(), action1=one[0].numpy(),
         prediction1=one[1].numpy(), meta=json.dumps(json.loads(extra["mosab.json"])), loaded=json.dumps(loaded))
"""


def record(task, agent, steps: int = 6) -> dict:
    """Prediction-only deployment with deterministic actions, as evaluation runs it:
    each step's observation and the agent's (unscaled) action and prediction."""
    agent.reset(task, np.arange(task.num_envs))
    rows = []
    for _ in range(steps):
        obs = task.observe()
        action, pred = agent.act(task, obs)
        rows.append({**{k: obs[k] for k in INPUTS}, "action": action, "prediction": pred})
        task.step(action * SCALE, pred)
    return {k: [r[k] for r in rows] for k in rows[0]}


def stacked(rec: dict) -> dict:
    return {k: np.concatenate(rec[k]) for k in INPUTS}


@pytest.fixture(scope="module")
def smoke_run(tmp_path_factory) -> Path:
    run_dir = tmp_path_factory.mktemp("export") / "smoke"
    res = run_mosab("train", "preset=smoke", "eval.after_train=false", "train.eval_every=0",
                    f"hydra.run.dir={run_dir}", timeout=900)
    assert res.returncode == 0, res.stderr[-2000:]
    return run_dir


@pytest.fixture(scope="module")
def exported(smoke_run) -> tuple[Path, dict]:
    res = run_mosab("export", f"checkpoint={smoke_run}", f"hydra.run.dir={smoke_run.parent / 'export-job'}",
                    timeout=900)
    assert res.returncode == 0, res.stderr[-2000:]
    lines = res.stdout.strip().splitlines()
    return Path(lines[-2]), json.loads(lines[-1])


def test_the_program_loads_with_torch_alone_and_acts_like_the_learned_agent(smoke_run, exported, tmp_path):
    program, summary = exported
    assert program == smoke_run / "export" / "policy.pt2" and summary["out"] == str(program)
    st = checkpoint_io.load(checkpoint_io.resolve(smoke_run))
    cfg = checkpoint_io.config(st)
    assert not cfg.train.bf16  # the program is float32; a bf16 agent would differ by bf16 rounding
    task = build_task(cfg, num_envs=4, seed=7)
    agent = LearnedAgent(checkpoint_io.load_model(st, task), deterministic=True, inputs=StateInputs.of(cfg.model),
                         temperature=TEMPERATURE * float(cfg.model.head.temperature))
    rec = record(task, agent)
    # the contract the program documents: the direction slot carries the previous prediction
    d = slots(task.num_bins, cfg.task.history, cfg.task.num_categories)["direction"]
    for t in range(1, len(rec["state"])):
        np.testing.assert_allclose(rec["state"][t][:, d], rec["prediction"][t - 1], atol=1e-6)

    np.savez(tmp_path / "in.npz", **stacked(rec))
    res = subprocess.run([sys.executable, "-I", "-c", LOAD_WITH_TORCH_ONLY, str(program), str(tmp_path / "in.npz"),
                          str(tmp_path / "out.npz")], cwd=tmp_path, capture_output=True, text=True, timeout=600)
    assert res.returncode == 0, res.stderr[-2000:]
    out = np.load(tmp_path / "out.npz")
    assert json.loads(str(out["loaded"])) == []
    want_action = np.concatenate(rec["action"]) * SCALE
    want_pred = np.concatenate(rec["prediction"])
    assert out["action"].dtype == np.float32 and out["action"].shape == want_action.shape == (24, 2)
    np.testing.assert_allclose(out["action"], want_action, atol=1e-5)
    np.testing.assert_allclose(out["prediction"], want_pred, atol=1e-5)
    np.testing.assert_allclose(out["action1"], want_action[:1], atol=1e-5)
    np.testing.assert_allclose(out["prediction1"], want_pred[:1], atol=1e-5)
    assert np.abs(out["action"]).max() <= SCALE + 1e-6
    assert json.loads(str(out["meta"]))["action_scale"] == SCALE


def test_the_metadata_holds_the_knobs_crops_and_state_layout(smoke_run, exported):
    program, summary = exported
    extra = {export.META_FILE: ""}
    torch.export.load(program, extra_files=extra)
    meta = json.loads(extra[export.META_FILE])
    cfg = checkpoint_io.config(checkpoint_io.load(checkpoint_io.resolve(smoke_run)))
    assert (meta["action_scale"], meta["temperature"], meta["inflate_m"]) == (0.55, 0.1, 0.05)
    assert {k: summary[k] for k in ("action_scale", "temperature", "inflate_m")} == \
        {"action_scale": 0.55, "temperature": 0.1, "inflate_m": 0.05}
    assert {k: meta["obs"][k] for k in ("coarse_px", "coarse_m", "fine_px", "fine_m")} == \
        {k: cfg.obs[k] for k in ("coarse_px", "coarse_m", "fine_px", "fine_m")}
    sl = slots(12, cfg.task.history, cfg.task.num_categories, target=True)
    assert meta["state"]["slots"] == {k: [v.start, v.stop] for k, v in sl.items()}
    assert meta["state"]["dim"] == sl["target"].stop == summary["state_dim"]
    assert meta["num_bins"] == 12 and meta["has_head"] is True and meta["mosab_version"]
    assert meta["target_hint"] is True and "target" in meta["state"]["slots"]  # the method reads the target slot
    assert meta["checkpoint"] == str((smoke_run / "checkpoints" / "latest.pt").resolve())


def test_a_run_ships_as_a_named_agent_that_evaluates_with_no_preset(smoke_run, tmp_path):
    run, shipped = tmp_path / "run", tmp_path / "shipped"
    shutil.copytree(smoke_run, run)
    evaluated = {"split": "test", "source": "procedural", "episodes": 60, "success_avg": 0.25, "spl_avg": 0.125,
                 "stochastic": False, "success_by_k": {"1": 0.5, "2": 0.25, "3": 0.0, "4": None}}
    (run / "eval" / "unseen" / ".hydra").mkdir(parents=True)
    (run / "eval" / "unseen" / "summary.json").write_text(json.dumps(evaluated))
    (run / "eval" / "unseen" / ".hydra" / "config.yaml").write_text("task:\n  max_steps: 1000\n")
    (run / "eval" / "paper").mkdir()  # no saved config (a study's in-process block): the run's evaluations' limit
    (run / "eval" / "paper" / "summary.json").write_text(json.dumps({**evaluated, "success_by_k": {"4": 0.1}}))
    env = {"MOSAB_CHECKPOINTS": str(shipped)}
    res = run_mosab("export", f"checkpoint={run}", "export.format=checkpoint", "export.name=tiny",
                    f"hydra.run.dir={tmp_path / 'ship'}", env=env)
    assert res.returncode == 0, res.stderr[-2000:]
    summary = json.loads(res.stdout.strip().splitlines()[-1])
    assert summary["out"] == str(shipped / "tiny.pt") and summary["name"] == "tiny"
    st = torch.load(shipped / "tiny.pt", weights_only=True)
    assert set(st) == {"model", "config", "counters", "card"}  # evaluates; no optimiser, RNG or env state
    original = checkpoint_io.load(checkpoint_io.resolve(run))
    assert st["model"].keys() == original["model"].keys()
    assert all(torch.equal(v, original["model"][k]) for k, v in st["model"].items())
    assert (shipped / "tiny.yaml").read_text() == st["config"]
    shipped_cfg, run_cfg = OmegaConf.create(st["config"]), OmegaConf.create(original["config"])
    assert shipped_cfg.pretrain.cache == "~/.cache/mosab/pretrain" and str(run_cfg.pretrain.cache) not in st["config"]
    shipped_cfg.pretrain.cache = run_cfg.pretrain.cache
    assert shipped_cfg == run_cfg  # the run's config, its maker's clone cache aside
    card = (shipped / "tiny.md").read_text()
    assert "mosab eval checkpoint=tiny" in card and f"| PPO env steps | {original['counters']['env_steps']} |" in card
    pretrained = json.loads((run / "train_summary.json").read_text())["pretrain_env_steps"]
    assert pretrained > 0 and f"| pre-training: teacher env steps | {pretrained} |" in card  # the smoke run's clone
    assert "preset=smoke" in card and "hydra.run.dir" not in card and str(tmp_path) not in card
    assert "| unseen | procedural/test | 60 | 1-3 | 1000 | 25.0 | 12.5 | deterministic |" in card
    cfg = checkpoint_io.config(original)
    limit = cfg.eval.task.get("max_steps", cfg.task.max_steps) if cfg.eval.get("task") else cfg.task.max_steps
    assert f"| paper | procedural/test | 60 | 4 | {limit} | 25.0 | 12.5 | deterministic |" in card
    # by name, with no preset: the evaluation takes the checkpoint's own (smoke) crops and model
    res = run_mosab("eval", "checkpoint=tiny", "scenes.num_scenes=1", "eval.episodes_per_scene=2", "task.max_steps=30",
                    f"hydra.run.dir={tmp_path / 'eval'}", env=env)
    assert res.returncode == 0, res.stderr[-2000:]
    result = json.loads(res.stdout.strip().splitlines()[-1])
    assert result["episodes"] == 2 and result["agent"] == "checkpoint:tiny"
    res = run_mosab("eval", "checkpoint=nobody", f"hydra.run.dir={tmp_path / 'bad'}", env=env)
    assert res.returncode == 2
    assert res.stderr.strip().splitlines()[-1] == (
        f"mosab: error: checkpoint='nobody' is neither a run folder, a file nor a shipped agent (shipped: tiny, "
        f"in {shipped})")


def test_a_study_arm_with_shipped_true_evaluates_its_shipped_agent_instead_of_training(smoke_run, tmp_path):
    shipped = tmp_path / "shipped"
    env = {"MOSAB_CHECKPOINTS": str(shipped)}
    res = run_mosab("export", f"checkpoint={smoke_run}", "export.format=checkpoint", f"hydra.run.dir={tmp_path / 's'}",
                    env=env)
    assert res.returncode == 0 and (shipped / "ours.pt").is_file(), res.stderr[-2000:]  # named by its arm
    runs = [tmp_path / "arm", tmp_path / "again"]
    for run in runs:
        res = run_mosab("train", "shipped=true", "preset=smoke", "scenes.num_scenes=1", "eval.episodes_per_scene=2",
                        f"hydra.run.dir={run}", env=env)
        assert res.returncode == 0, res.stderr[-2000:]
        assert not (run / "metrics.csv").exists() and not (run / "checkpoints").exists()  # nothing trained
    for block in ("seen", "unseen"):
        assert json.loads((runs[0] / "eval" / block / "summary.json").read_text())["agent"] == "checkpoint:ours"
        first, again = (pd.read_csv(r / "eval" / block / "episodes.csv") for r in runs)
        pd.testing.assert_frame_equal(first.drop(columns="time_s"), again.drop(columns="time_s"))  # same seed, same numbers
    one = tmp_path / "unseen-only"
    res = run_mosab("train", "shipped=true", "preset=smoke", "scenes.num_scenes=1", "eval.episodes_per_scene=1",
                    "eval.splits.seen=null", f"hydra.run.dir={one}", env=env)
    assert res.returncode == 0 and sorted(p.name for p in (one / "eval").iterdir()) == ["unseen"], res.stderr[-2000:]
    res = run_mosab("train", "shipped=true", "+ablation=map_only", "preset=smoke", f"hydra.run.dir={tmp_path / 'm'}",
                    env=env)
    assert res.returncode == 2 and "checkpoint='map_only' is neither" in res.stderr and "shipped: ours" in res.stderr


def test_an_unknown_format_or_a_missing_checkpoint_is_a_one_line_error(smoke_run, tmp_path):
    res = run_mosab("export", f"checkpoint={smoke_run}", "export.format=tflite", f"hydra.run.dir={tmp_path / 'a'}")
    assert res.returncode == 2
    assert res.stderr.strip().splitlines()[-1] == \
        "mosab: error: export.format='tflite' is not supported; use export.format=torch_export or checkpoint"
    res = run_mosab("export", f"checkpoint={tmp_path / 'nowhere'}", f"hydra.run.dir={tmp_path / 'b'}")
    assert res.returncode == 2 and "does not exist" in res.stderr and "checkpoint=" in res.stderr


@pytest.mark.parametrize("overrides", [("action=diffdrive_tanh",), ("+ablation=discrete_actions",),
                                       ("+ablation=reverse",),
                                       ("+ablation=map_only",), ("+ablation=goal_prediction",),
                                       ("+ablation=no_target_hint",),
                                       ("encoder=paper", "obs.coarse_px=40", "obs.fine_px=40")],
                         ids=lambda o: " ".join(o))
def test_every_action_parametrisation_and_head_exports_like_the_agent(tmp_path, overrides):
    """Untrained models of the other components, through a checkpoint file: the
    program's action is the agent's deterministic one, the map-only prediction uniform."""
    with initialize_config_module("mosab.conf", version_base="1.3"):
        cfg = compose("config", overrides=["command=export", "preset=smoke", "world.num_envs=2", *overrides])
    task = build_task(cfg)
    from mosab.agents.policy import build_model

    torch.manual_seed(0)  # the init draws from torch's global generator: whatever ran before in this process
    model = build_model(cfg, task.observe(), task.num_bins, cfg.task.history, cfg.task.num_categories)
    last = [m for m in model.actor.modules() if isinstance(m, torch.nn.Linear)][-1]
    last.weight.data.mul_(1000.0)  # init's 0.01 gain gives ~0 actions: make them reach the squashing/clipping
    ck = tmp_path / "ck.pt"
    torch.save({"config": OmegaConf.to_container(cfg, resolve=True), "model": model.modules().state_dict()}, ck)
    job = OmegaConf.merge(cfg, {"checkpoint": str(ck)})
    summary = export.export(job)
    assert summary["out"] == str(tmp_path / "ck.pt2")
    st = checkpoint_io.load(ck)
    agent = LearnedAgent(checkpoint_io.load_model(st, task), temperature=TEMPERATURE, inputs=StateInputs.of(cfg.model))
    rec = record(task, agent, steps=3)
    policy = torch.export.load(summary["out"]).module()
    with torch.no_grad():
        action, pred = policy(*(torch.from_numpy(v) for v in stacked(rec).values()))
    np.testing.assert_allclose(action.numpy(), np.concatenate(rec["action"]) * SCALE, atol=1e-5)
    assert np.abs(action.numpy()).max() > 0.9 * SCALE
    if rec["prediction"][0] is None:
        np.testing.assert_allclose(pred.numpy(), 1 / 12)
    else:
        np.testing.assert_allclose(pred.numpy(), np.concatenate(rec["prediction"]), atol=1e-5)


def test_a_shipped_agent_exports_to_the_working_directory_not_beside_itself(tmp_path, monkeypatch):
    """A shipped agent's folder is inside the package when mosab is installed: by name or
    as a file of it, the program lands in the working directory; export.out still wins."""
    with initialize_config_module("mosab.conf", version_base="1.3"):
        cfg = compose("config", overrides=["command=export", "preset=smoke", "world.num_envs=2"])
    task = build_task(cfg)
    from mosab.agents.policy import build_model

    model = build_model(cfg, task.observe(), task.num_bins, cfg.task.history, cfg.task.num_categories)
    shipped, work = tmp_path / "shipped", tmp_path / "work"
    shipped.mkdir()
    work.mkdir()
    torch.save({"config": OmegaConf.to_container(cfg, resolve=True), "model": model.modules().state_dict()},
               shipped / "tiny.pt")
    monkeypatch.setenv("MOSAB_CHECKPOINTS", str(shipped))
    monkeypatch.chdir(work)
    for checkpoint in ("tiny", str(shipped / "tiny.pt")):
        (work / "tiny.pt2").unlink(missing_ok=True)
        summary = export.export(OmegaConf.merge(cfg, {"checkpoint": checkpoint}))
        assert summary["out"] == str(work / "tiny.pt2") and (work / "tiny.pt2").is_file()
        assert summary["checkpoint"] == str(shipped / "tiny.pt")
    assert sorted(p.name for p in shipped.iterdir()) == ["tiny.pt"]
    summary = export.export(OmegaConf.merge(cfg, {"checkpoint": "tiny", "export": {"out": str(tmp_path / "r.pt2")}}))
    assert summary["out"] == str(tmp_path / "r.pt2") and (tmp_path / "r.pt2").is_file()


def test_a_run_folders_checkpoint_is_its_best_or_its_latest_as_eval_pick_says(tmp_path):
    (tmp_path / "checkpoints").mkdir()
    for name in ("best", "latest"):
        (tmp_path / "checkpoints" / f"{name}.pt").touch()
    assert checkpoint_io.resolve(tmp_path).name == "best.pt"
    assert checkpoint_io.of(job_config(f"checkpoint={tmp_path}", "eval.pick=best")).name == "best.pt"
    assert checkpoint_io.of(job_config(f"checkpoint={tmp_path}")).name == "latest.pt"  # the default
    (tmp_path / "checkpoints" / "best.pt").unlink()  # no periodic evaluation: the latest
    assert checkpoint_io.resolve(tmp_path).name == "latest.pt"
    assert config_error("eval.pick=final") == \
        "eval.pick='final' is not a checkpoint of a run folder; use one of best, latest"
