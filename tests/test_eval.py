"""The evaluation loop and `mosab eval`: fixed paired episode sets, slot
dealing, per-episode rows, outputs and the summary line."""
from __future__ import annotations

import json

import numpy as np
import pandas as pd
import pytest

from conftest import run_mosab
from mosab.agents.simple import OracleAgent, RandomAgent
from mosab.eval.evaluate import run_episodes
from mosab.sim.sources import ProceduralSource
from mosab.sim.world import WorldConfig
from mosab.task.config import TaskConfig
from mosab.task.core import ObsConfig, SearchTask
from mosab.task.episodes import episode_set

SMALL = ObsConfig(coarse_px=32, fine_px=24)
PAIRED = ["episode", "scene", "k", "ref_optimal", "ref_greedy"]


def make_task(num_envs: int, max_steps: int = 1000) -> SearchTask:
    return SearchTask(ProceduralSource("test", num_scenes=2), TaskConfig(max_steps=max_steps),
                      WorldConfig(num_envs=num_envs), SMALL, seed=0)


@pytest.fixture(scope="module")
def runs():
    task = make_task(4)
    episodes = episode_set(task.world.scenes, task.task_cfg, 3, seed=1000)
    first = run_episodes(OracleAgent(task), task, episodes)
    again = run_episodes(OracleAgent(task), task, episode_set(task.world.scenes, task.task_cfg, 3, seed=1000))
    rand = run_episodes(RandomAgent(task), task, episodes)
    return task, episodes, first, again, rand


def test_episode_sets_are_paired_across_agents_and_identical_across_runs(runs):
    _, episodes, first, again, rand = runs
    assert list(first["episode"]) == list(range(len(episodes))) == list(range(6))  # 6 episodes on 4 envs
    pd.testing.assert_frame_equal(first[PAIRED], rand[PAIRED])
    pd.testing.assert_frame_equal(first.drop(columns="time_s"), again.drop(columns="time_s"))
    assert first["scene"].tolist() == ["procedural-test-0000"] * 3 + ["procedural-test-0001"] * 3


def test_rows_agree_with_the_task_and_with_each_other(runs):
    _, episodes, first, _, _ = runs
    fresh = make_task(1)
    for row, ep in zip(first.itertuples(), episodes):
        fresh.reset(np.array([0]), [ep])
        assert row.ref_optimal == pytest.approx(fresh.ref_optimal[0]) and row.k == ep.k
        assert row.ref_greedy >= row.ref_optimal - 1e-9
    assert (first["progress"] == first["num_found"] / first["k"]).all()
    won = first[first["success"] == 1]
    assert len(won) >= 5
    np.testing.assert_allclose(won["ppl"], won["spl"])  # everything found at the end: PPL = SPL
    assert (first["path_last_find"] <= first["path_length"] + 1e-9).all()
    assert set(first["end"]) <= {"success", "steps", "collisions"}


def test_idle_slots_are_ignored_and_the_curriculum_is_restored():
    task = make_task(8, max_steps=200)
    episodes = episode_set(task.world.scenes, task.task_cfg, 1, seed=1000)
    mode = lambda count: np.zeros(count, bool)  # noqa: E731 - a stand-in curriculum: ground-truth episodes
    task.episode_mode = mode
    df = run_episodes(RandomAgent(task), task, episodes)
    assert len(df) == 2 and (df["steps"] == 200).all()
    assert task.episode_mode is mode and task.pred_episode.all()  # prediction-only while evaluating


def test_action_scale_slows_the_agent_down():
    task = make_task(2, max_steps=1500)
    episodes = episode_set(task.world.scenes, task.task_cfg, 1, seed=1000)
    full = run_episodes(OracleAgent(task), task, episodes)
    slow = run_episodes(OracleAgent(task), task, episodes, action_scale=0.55)
    assert (slow["success"] == 1).all() and (slow["steps"] > 1.3 * full["steps"]).all()


def test_mosab_eval_writes_episodes_summary_figures_and_ends_with_the_json(tmp_path):
    run_dir = tmp_path / "run"
    res = run_mosab("eval", "agent=oracle", "scenes.split=test", "scenes.num_scenes=2", "eval.episodes_per_scene=3",
                    "eval.figures=2", "task.max_steps=600", f"hydra.run.dir={run_dir}", cwd=tmp_path)
    assert res.returncode == 0, res.stderr
    summary = json.loads(res.stdout.strip().splitlines()[-1])
    assert {"success_avg", "spl_avg", "spl_greedy_avg", "ppl_avg", "progress_avg", "episodes_per_s"} <= set(summary)
    assert summary["episodes"] == 6 and summary["agent"] == "oracle" and summary["split"] == "test"
    assert list(summary["success_by_k"]) == ["1", "2", "3", "4", "5", "6"] and summary["spl_by_k"]["4"] is None
    assert "k=1" in res.stdout and "procedural-test-0001" in res.stdout
    df = pd.read_csv(run_dir / "episodes.csv")
    assert len(df) == 6 and {"success", "spl", "spl_greedy", "ppl", "progress", "collisions", "time_s"} <= set(df)
    saved = json.loads((run_dir / "summary.json").read_text())
    assert saved["success_avg"] == summary["success_avg"] and set(saved["per_scene"]) == set(df["scene"])
    pngs = sorted(p.name for p in (run_dir / "figures").glob("*.png"))
    assert pngs == ["episode-0000.png", "episode-0005.png"]


def test_mosab_eval_needs_exactly_one_agent(tmp_path):
    res = run_mosab("eval", "scenes.num_scenes=1", f"hydra.run.dir={tmp_path}/run", cwd=tmp_path)
    assert res.returncode == 2 and "exactly one of agent" in res.stderr and "Traceback" not in res.stderr
