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
from mosab.eval.metrics import OUTCOMES, classify_outcomes
from mosab.sim.sources import ProceduralSource
from mosab.sim.world import WorldConfig
from mosab.task.config import TaskConfig
from mosab.task.core import ObsConfig, SearchTask
from mosab.task.episodes import episode_set

SMALL = ObsConfig(coarse_px=32, fine_px=24)
PAIRED = ["episode", "scene", "k", "ref_optimal", "ref_greedy"]


def make_task(num_envs: int, max_steps: int = 1000, max_collisions: int = 600) -> SearchTask:
    return SearchTask(ProceduralSource("test", num_scenes=2), TaskConfig(max_steps=max_steps,
                      max_collisions=max_collisions), WorldConfig(num_envs=num_envs), SMALL, seed=0)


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


def test_outcomes_of_hand_made_episodes():
    # success, collision limit, truncated flags, displacement over the window -> outcome
    cases = [(True, False, False, 0.0, "success"),  # found everything, never moved much
             (True, True, False, 5.0, "success"),  # the last find and the collision limit in one step
             (False, True, False, 0.0, "collision_limit"),  # pressed into a wall until the limit
             (False, False, True, 0.0, "stuck"),
             (False, False, True, 0.2999, "stuck"),
             (False, False, True, 0.3, "timeout_moving"),  # the threshold itself is not below it
             (False, False, True, 2.5, "timeout_moving")]
    success, coll, trunc, disp, want = zip(*cases)
    got = classify_outcomes(success, coll, trunc, disp, stuck_m=0.3)
    assert list(got) == list(want) and set(got) == set(OUTCOMES)
    assert list(classify_outcomes([False], [False], [True], [0.3], stuck_m=0.31)) == ["stuck"]
    with pytest.raises(ValueError, match="has not ended"):
        classify_outcomes([False], [False], [False], [0.0], stuck_m=0.3)


class _Constant:
    """Always the same action; records every env's position before each step."""

    needs_observation = False

    def __init__(self, action):
        self.action, self.xy = np.asarray(action, float), []

    def reset(self, task, env_ids):
        pass

    def act(self, task, obs=None):
        self.xy.append(task.world.pose[:, :2].copy())
        return np.tile(self.action, (task.num_envs, 1)), None


@pytest.mark.parametrize("max_steps", [150, 60])  # longer and shorter than the 100-step window
def test_window_displacement_is_the_last_10_s_of_the_path(max_steps):
    task = make_task(1, max_steps=max_steps)
    episodes = episode_set(task.world.scenes, task.task_cfg, 1, seed=1000)[:1]
    agent = _Constant([0.6, 0.3])  # a wide arc: it moves, and it may reach walls
    row = run_episodes(agent, task, episodes, stuck_window_s=10.0, stuck_m=0.3).iloc[0]
    path = np.array([*(xy[0] for xy in agent.xy[: int(row.steps)]), task.world.pose[0, :2]])  # after steps 0..T
    start = max(0, int(row.steps) - 100)
    assert row.window_disp_m == pytest.approx(np.hypot(*(path[-1] - path[start])), abs=1e-4)
    expected = classify_outcomes([row.success == 1], [False], [row.end == "steps"], [row.window_disp_m], 0.3)[0]
    assert row.outcome == expected
    assert (row.window_v, row.window_w_abs) == pytest.approx((0.6, 0.3))  # the commands of that window


def test_spinning_in_place_is_stuck_and_the_collision_limit_is_its_own_outcome():
    task = make_task(4, max_steps=150)
    episodes = episode_set(task.world.scenes, task.task_cfg, 2, seed=1000)
    spin = run_episodes(_Constant([0.0, 1.0]), task, episodes)
    assert set(spin.outcome) <= {"stuck", "success"} and (spin.outcome == "stuck").sum() >= 3
    assert (spin.loc[spin.outcome == "stuck", "window_disp_m"] < 1e-9).all()
    stalled = spin[spin.outcome == "stuck"]  # stuck in open space: no collision, v = 0
    assert (stalled.window_v == 0).all() and (stalled.window_w_abs == 1.0).all() and (stalled.window_collisions == 0).all()
    pressed = run_episodes(_Constant([1.0, 0.0]), make_task(4, max_steps=400), episodes)
    pressed = pressed[pressed.outcome == "stuck"]  # straight into a wall: every step of the window collides
    assert len(pressed) >= 1 and (pressed.window_collisions == 100).all() and (pressed.window_v == 1.0).all()
    task = make_task(4, max_steps=600, max_collisions=0)  # the first collision step ends the episode
    ahead = run_episodes(_Constant([1.0, 0.0]), task, episodes)
    assert (ahead.outcome == "collision_limit").sum() >= 3
    assert ((ahead.outcome == "collision_limit") == (ahead.end == "collisions")).all()
    assert (ahead.loc[ahead.outcome == "collision_limit", "collisions"] == 1).all()
    for df in (spin, pressed, ahead):  # a found target was seen first; a spinning robot scans the room around it
        assert ((df.seen_unfound == df.targets_seen - df.num_found) & (df.targets_seen <= df.k)).all()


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
    assert (full.targets_seen == full.k).all() and (full.seen_unfound == 0).all()  # every target seen, then found


def test_mosab_eval_writes_episodes_summary_figures_and_ends_with_the_json(tmp_path):
    run_dir = tmp_path / "run"
    res = run_mosab("eval", "agent=oracle", "scenes.split=test", "scenes.num_scenes=2", "eval.episodes_per_scene=3",
                    "eval.figures=2", "task.max_steps=600", f"hydra.run.dir={run_dir}", cwd=tmp_path)
    assert res.returncode == 0, res.stderr
    summary = json.loads(res.stdout.strip().splitlines()[-1])
    assert {"success_avg", "spl_avg", "spl_greedy_avg", "ppl_avg", "progress_avg", "episodes_per_s"} <= set(summary)
    assert summary["episodes"] == 6 and summary["agent"] == "oracle" and summary["split"] == "test"
    assert list(summary["success_by_k"]) == ["1", "2", "3", "4", "5", "6"]
    assert all(v is not None for v in summary["spl_by_k"].values())  # 2 scenes x 3: k = 1-6 once each over the set
    assert "k=1" in res.stdout and "procedural-test-0001" in res.stdout
    df = pd.read_csv(run_dir / "episodes.csv")
    assert sorted(df["k"]) == [1, 2, 3, 4, 5, 6]
    assert len(df) == 6 and {"success", "spl", "spl_greedy", "ppl", "progress", "collisions", "time_s"} <= set(df)
    saved = json.loads((run_dir / "summary.json").read_text())
    assert saved["success_avg"] == summary["success_avg"] and set(saved["per_scene"]) == set(df["scene"])
    pngs = sorted(p.name for p in (run_dir / "figures").glob("*.png"))
    assert pngs == ["episode-0000.png", "episode-0005.png"]
    # every episode has one outcome, consistent with how it ended; the fractions add up
    assert set(df["outcome"]) <= set(OUTCOMES) and df["outcome"].notna().all()
    assert ((df["outcome"] == "success") == (df["end"] == "success")).all()
    assert ((df["outcome"] == "collision_limit") == (df["end"] == "collisions")).all()
    frac = saved["outcome_frac"]
    assert set(frac) == set(OUTCOMES) and sum(frac.values()) == pytest.approx(1, abs=1e-3)
    for o in OUTCOMES:
        assert frac[o] == pytest.approx((df["outcome"] == o).mean(), abs=1e-4)
    for k, part in saved["outcome_frac_by_k"].items():
        sub = df[df["k"] == int(k)]
        assert (part is None) == sub.empty
        if part is not None:
            assert sum(part.values()) == pytest.approx(1, abs=1e-3)
            assert part["success"] == pytest.approx(sub["success"].mean(), abs=1e-4)
    assert "outcomes (percent): success" in res.stdout


@pytest.mark.parametrize("override", ["eval.stuck_m=0", "eval.stuck_window_s=-1", "eval.stuck_m=far"])
def test_stuck_settings_must_be_positive_numbers(tmp_path, override):
    res = run_mosab("eval", "agent=random", "scenes.num_scenes=1", "eval.episodes_per_scene=1", override,
                    f"hydra.run.dir={tmp_path}/run", cwd=tmp_path)
    key = override.split("=")[0]
    assert res.returncode == 2 and f"{key} must be a number > 0" in res.stderr and "Traceback" not in res.stderr


def test_mosab_eval_needs_exactly_one_agent(tmp_path):
    res = run_mosab("eval", "scenes.num_scenes=1", f"hydra.run.dir={tmp_path}/run", cwd=tmp_path)
    assert res.returncode == 2 and "exactly one of agent" in res.stderr and "Traceback" not in res.stderr


class _Guessing(_Constant):
    """Spins on the spot and predicts either "straight ahead" (a guess that turns with the
    robot) or the bin of world angle 0 (a guess that holds still while the robot turns)."""

    def __init__(self, world_fixed: bool):
        super().__init__([0.0, 1.0])
        self.world_fixed = world_fixed

    def act(self, task, obs=None):
        action, _ = super().act(task, obs)
        bins = np.zeros(task.num_envs, np.int64)
        if self.world_fixed:
            bins = np.round(-task.world.pose[:, 2] / (2 * np.pi / task.num_bins)).astype(np.int64) % task.num_bins
        return action, np.eye(task.num_bins, dtype=np.float32)[bins]


def test_episode_rows_tell_a_prediction_that_turns_with_the_robot_from_one_that_holds_still():
    task = make_task(2, max_steps=120)
    episodes = episode_set(task.world.scenes, task.task_cfg, 1, seed=1000)
    turning = run_episodes(_Guessing(world_fixed=False), task, episodes)
    fixed = run_episodes(_Guessing(world_fixed=True), task, episodes)
    assert (turning.pred_world_circvar > 0.8).all() and (fixed.pred_world_circvar < 0.05).all()
    # the label does not care what the agent guesses; spinning on the spot, it holds still too
    np.testing.assert_allclose(turning.label_world_circvar, fixed.label_world_circvar)
    assert (fixed.label_world_circvar < 0.05).all()
    blind = run_episodes(_Constant([0.0, 1.0]), task, episodes)  # no predictions (SGoLAM, the oracle): NaN
    assert blind.pred_world_circvar.isna().all() and blind.label_world_circvar.isna().all()


def test_a_learned_agents_episodes_do_not_depend_on_the_batch_or_the_slot_they_run_in():
    """An episode dealt to a slot that ran another one starts as in a fresh slot (its
    first crops draw no leftover prediction), so the rows of a learned agent are the same
    with 2 envs (3 of the 5 episodes in reused slots) as with 5."""
    from omegaconf import open_dict

    from mosab.agents import checkpoint_io
    from mosab.agents.learned import LearnedAgent
    from mosab.precision import eval_bf16
    from mosab.task.core import StateInputs, build_task

    st = checkpoint_io.load(checkpoint_io.resolve("ours"))
    cfg = checkpoint_io.config(st)
    with open_dict(cfg):
        cfg.task.max_steps = 40
    rows = []
    for n in (2, 5):
        task = build_task(cfg, num_envs=n)
        agent = LearnedAgent(checkpoint_io.load_model(st, task), bf16=eval_bf16("auto", cfg.train.bf16),
                             inputs=StateInputs.of(cfg.model))
        rows.append(run_episodes(agent, task, episode_set(task.world.scenes, task.task_cfg, 1, seed=1000)[:5]))
    assert len(rows[0]) == 5 and rows[0]["path_length"].gt(0).all()
    pd.testing.assert_frame_equal(rows[0].drop(columns="time_s"), rows[1].drop(columns="time_s"))
