"""The baselines: path follower, stuck recovery, SGoLAM's frontier choice, and
the oracle / SGoLAM / random success rates on procedural test apartments."""
from __future__ import annotations

import numpy as np
import pytest
from omegaconf import OmegaConf

from mosab.agents.base import make_agent
from mosab.agents.follower import FollowerConfig, PathFollower, carrot, steer
from mosab.agents.sgolam import SGoLAMAgent
from mosab.agents.simple import OracleAgent, RandomAgent
from mosab.errors import ConfigError
from mosab.eval.evaluate import run_episodes
from mosab.eval.metrics import format_table
from mosab.mapping.palette import Code
from mosab.registry import RegistryError
from mosab.sim import geodesic
from mosab.sim.scene import Scene, SemanticClass, traversable_from_classes
from mosab.sim.sources import ProceduralSource
from mosab.sim.world import WorldConfig
from mosab.task.config import TaskConfig
from mosab.task.core import ObsConfig, SearchTask
from mosab.task.episodes import Episode, episode_set

CELL = 0.033
SMALL = ObsConfig(coarse_px=32, fine_px=24)


def room(h=120, w=200) -> Scene:
    classes = np.zeros((h, w), np.uint8)
    classes[[0, -1], :] = SemanticClass.WALL
    classes[:, [0, -1]] = SemanticClass.WALL
    return Scene("room", classes, traversable_from_classes(classes, CELL, 0.18), CELL)


def procedural_task(num_scenes: int, max_steps: int) -> SearchTask:
    return SearchTask(ProceduralSource("test", num_scenes=num_scenes), TaskConfig(max_steps=max_steps),
                      WorldConfig(num_envs=16), SMALL, seed=0)


# -- path follower ----------------------------------------------------------------

def test_steer_turns_in_place_beyond_20_degrees_else_drives_with_cos():
    err = np.array([0.0, 0.3, -0.3, np.deg2rad(21), -2.0])
    a = steer(err)
    np.testing.assert_allclose(a[:, 0], [1.0, np.cos(0.3), np.cos(0.3), 0.0, 0.0])
    np.testing.assert_allclose(a[:, 1], [0.0, 0.6, -0.6, min(1.0, 2 * np.deg2rad(21)), -1.0])


def test_carrot_keeps_line_of_sight_where_a_fixed_lookahead_cuts_the_corner():
    trav = np.zeros((60, 60), bool)
    trav[5:16, 5:51] = True  # a corridor along x ...
    trav[5:56, 40:51] = True  # ... turning up along y at its end
    field = geodesic.distance_field(trav, np.array([[52, 45]]), CELL)
    fields, t = field[None, None], trav[None]
    h, w, origin = np.array([60], np.int32), np.array([60], np.int32), np.zeros((1, 2))
    pose = np.array([[35.5 * CELL, 14.5 * CELL, 0.0]])
    straight, _ = geodesic.waypoint(fields, np.zeros(1, np.int64), t, h, w, origin, CELL, pose, 0.6)
    xy, ok = carrot(fields, np.zeros(1, np.int64), t, h, w, origin, CELL, pose, 0.6)

    def clear(end):
        pts = pose[0, :2] + np.linspace(0, 1, 200)[:, None] * (end - pose[0, :2])
        rc = np.floor(pts[:, ::-1] / CELL).astype(int)
        return bool(trav[rc[:, 0], rc[:, 1]].all())

    assert ok[0] and clear(xy[0])
    assert not clear(straight[0])  # the label's straight line would clip the inner corner
    assert field[tuple(np.floor(xy[0, ::-1] / CELL).astype(int))] < field[14, 35]  # and it is ahead on the path


def test_stuck_robot_backs_up_then_turns_then_drives_again():
    scene = room()
    ep = Episode(0, (scene.shape[1] * CELL - 0.5, 2.0, 0.0), (0,), ((1.0, 1.0),))  # facing the east wall
    task = SearchTask([scene], TaskConfig(), WorldConfig(num_envs=1), SMALL, seed=0)
    task.reset(np.array([0]), [ep])
    for _ in range(10):
        task.step(np.array([[1.0, 0.0]]))  # up against it
    cfg = FollowerConfig()
    f = PathFollower(1, cfg, 10.0, 1.0, np.random.default_rng(0))
    f.reset(np.array([0]), task.world.pose)
    log = []
    for _ in range(20):
        a, _ = f(np.zeros(1), task.world.pose, np.ones(1, bool))
        log.append(a[0].copy())
        task.step(a)
    log = np.array(log)
    assert (log[:5, 0] > 0).all()  # 0.5 s of forward into the wall ...
    assert (log[5:10, 0] < 0).all() and (log[5:10, 1] == 0).all()  # ... 0.5 s backing up ...
    turn = log[10:10 + f.turn_steps]
    assert (turn[:, 0] == 0).all() and abs(turn[:, 1].sum() * 0.1) == pytest.approx(np.deg2rad(30))
    assert log[10 + f.turn_steps, 0] > 0  # ... then forward again


# -- SGoLAM's frontier choice -------------------------------------------------------

def test_sgolam_goes_to_the_medoid_of_the_largest_frontier_cluster():
    scene = room(120, 200)
    task = SearchTask([scene], TaskConfig(), WorldConfig(num_envs=1), SMALL, seed=0)
    task.reset(np.array([0]), [Episode(0, (20.5 * 4 * CELL, 15.5 * 4 * CELL, 0.0), (0,), ((1.0, 1.0),))])
    codes = np.full((30, 50), Code.UNEXPLORED, np.uint8)  # the 4x4-cell map level
    codes[5:25, 5:45] = Code.FREE
    codes[4, 4:46] = codes[25, 4:46] = codes[4:26, 4] = Code.WALL
    codes[25, 10:13] = Code.UNEXPLORED  # a 3-cell gap at the top; the right side is open (20 cells)
    task.map.levels[2][0] = codes
    agent = SGoLAMAgent(task)
    agent.reset(task, np.array([0]))
    seeds, medoid_xy, cluster = agent._frontier(task, 0, np.ones((60, 100), bool))
    rows, cols = np.nonzero(cluster)
    assert set(cols) == {44} and set(rows) == set(range(6, 24))  # free, unknown beside it, no wall beside it
    assert medoid_xy == pytest.approx([(44.5) * 4 * CELL, 14.5 * 4 * CELL], abs=4 * CELL)
    assert (seeds // 2 == [[14, 44]]).all() or (seeds // 2 == [[15, 44]]).all()
    nearest = SGoLAMAgent(task, frontier="nearest")
    task.world.pose[0, :2] = (11.5 * 4 * CELL, 16.5 * 4 * CELL)  # 1 m below the small gap
    nearest.reset(task, np.array([0]))
    _, _, small = nearest._frontier(task, 0, np.ones((60, 100), bool))
    assert set(np.nonzero(small)[0]) == {24}


# -- success rates ------------------------------------------------------------------

@pytest.fixture(scope="module")
def oracle_and_random():
    task = procedural_task(5, max_steps=1500)
    episodes = episode_set(task.world.scenes, task.task_cfg, 6, seed=1000)  # 30 episodes, k = 1..6
    oracle = run_episodes(OracleAgent(task), task, episodes)
    rand = run_episodes(RandomAgent(task), task, episodes)
    return oracle, rand


def test_the_oracle_finds_everything(oracle_and_random):
    oracle, _ = oracle_and_random
    print(format_table(oracle, "oracle"))
    assert len(oracle) == 30 and set(oracle["k"]) == set(range(1, 7))
    assert oracle["success"].mean() >= 0.95
    assert (oracle["collisions"] < 100).all()


def test_random_actions_are_far_below(oracle_and_random):
    oracle, rand = oracle_and_random
    assert rand["success"].mean() <= 0.15
    assert rand["progress"].mean() < oracle["progress"].mean() - 0.5


def test_sgolam_finds_all_objects_in_most_procedural_test_episodes():
    task = procedural_task(4, max_steps=3500)
    episodes = episode_set(task.world.scenes, task.task_cfg, 6, seed=1000)  # 24 episodes, k = 1..6
    df = run_episodes(SGoLAMAgent(task), task, episodes)
    print(format_table(df, "sgolam"))
    assert df["success"].mean() >= 0.8
    assert df["spl"].mean() > 0.3


def test_sgolams_plans_searched_to_a_horizon_drive_as_whole_map_plans(monkeypatch):
    import mosab.agents.sgolam as sgolam

    task = procedural_task(4, max_steps=1500)
    episodes = episode_set(task.world.scenes, task.task_cfg, 2, seed=1000)
    horizon = run_episodes(SGoLAMAgent(task), task, episodes)
    monkeypatch.setattr(sgolam, "_HORIZON_SLACK_M", np.inf)
    whole = run_episodes(SGoLAMAgent(task), task, episodes)
    cols = ["success", "num_found", "steps", "collisions", "path_length", "spl"]
    assert horizon[cols].equals(whole[cols])


# -- construction from the config ---------------------------------------------------

def _cfg(**kw):
    return OmegaConf.create({"seed": 0, "agent": None, "checkpoint": None, **kw})


def test_make_agent_from_the_config():
    task = SearchTask([room()], TaskConfig(), WorldConfig(num_envs=2), SMALL, seed=0)
    agent = make_agent(_cfg(agent={"name": "sgolam", "replan_hz": 5.0, "follower": {"turn_deg": 30}}), task)
    assert isinstance(agent, SGoLAMAgent) and agent.replan_steps == 2
    assert agent.follower.cfg.turn_deg == 30
    with pytest.raises(ConfigError, match="exactly one of agent"):
        make_agent(_cfg(), task)
    with pytest.raises(ConfigError, match="exactly one of agent"):
        make_agent(_cfg(agent={"name": "oracle"}, checkpoint="runs/x"), task)
    with pytest.raises(ConfigError, match="unknown parameter.*replan_rate"):
        make_agent(_cfg(agent={"name": "sgolam", "replan_rate": 2}), task)
    with pytest.raises(ConfigError, match="lookahead_m must be float"):
        make_agent(_cfg(agent={"name": "oracle", "lookahead_m": "far"}), task)
    with pytest.raises(RegistryError, match="oracle.*random.*sgolam"):
        make_agent(_cfg(agent={"name": "sgolem"}), task)


def test_random_agent_is_uniform_and_seeded():
    task = SearchTask([room()], TaskConfig(), WorldConfig(num_envs=4), SMALL, seed=0)
    a = RandomAgent(task, seed=3).act(task)[0]
    b = RandomAgent(task, seed=3).act(task)[0]
    assert a.shape == (4, 2) and np.array_equal(a, b)
    many = np.concatenate([RandomAgent(task, seed=s).act(task)[0] for s in range(200)])
    assert many.min() >= -1 and many.max() <= 1 and abs(many.mean()) < 0.1
