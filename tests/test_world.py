"""The batched world: motion never enters obstacles, the camera, goals and labels."""
from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings, strategies as st

from conftest import SHARED_SCENES
from mosab.errors import ConfigError
from mosab.sim.scene import Scene, SemanticClass, traversable_from_classes
from mosab.sim.sources import IGibsonSource, ProceduralSource
from mosab.sim.world import World, WorldConfig

CELL = 0.033


def room(h: int = 120, w: int = 200, radius: float = 0.18) -> Scene:
    classes = np.zeros((h, w), np.uint8)
    classes[[0, -1], :] = SemanticClass.WALL
    classes[:, [0, -1]] = SemanticClass.WALL
    return Scene("room", classes, traversable_from_classes(classes, CELL, radius), CELL)


def on_traversable(world: World) -> np.ndarray:
    rc = world.cells(world.pose[:, :2])
    n = np.arange(world.num_envs)
    inside = (rc[:, 0] >= 0) & (rc[:, 0] < world.h) & (rc[:, 1] >= 0) & (rc[:, 1] < world.w)
    return inside & world.trav[n, rc[:, 0].clip(0), rc[:, 1].clip(0)]


PROCEDURAL = ProceduralSource("test", num_scenes=6, base_seed=11)
SOURCES = [PROCEDURAL] + ([IGibsonSource(root=SHARED_SCENES, names=["Rs_int", "Benevolence_0_int"])]
                          if SHARED_SCENES.is_dir() else [])


@settings(max_examples=12, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(seed=st.integers(0, 2**31 - 1), source=st.sampled_from(range(len(SOURCES))),
       bias=st.floats(-1, 1), steps=st.integers(50, 400))
def test_robot_never_ends_inside_an_obstacle(seed, source, bias, steps):
    world = World(SOURCES[source], WorldConfig(num_envs=8), seed=seed)
    rng = np.random.default_rng(seed)
    for _ in range(steps):
        a = rng.uniform(-1, 1, (8, 2))
        a[:, 0] = np.clip(a[:, 0] + bias, -1, 1)  # drive into walls a lot
        world.step(a)
        assert on_traversable(world).all()
    assert world.collision_count.sum() > 0 or bias < 0.5


def test_driving_into_a_wall_collides_and_counts():
    world = World([room()], WorldConfig(num_envs=1), seed=0)
    world.reset_poses([0], np.array([[3.0, 2.0, 0.0]]))  # facing +x, wall at x = 6.6 - radius
    for _ in range(200):
        world.step(np.array([[1.0, 0.0]]))
    assert world.collision_count[0] > 100
    assert world.pose[0, 0] == pytest.approx(200 * CELL - CELL - 0.18, abs=2 * CELL)
    assert world.path_length[0] == pytest.approx(world.pose[0, 0] - 3.0, abs=1e-6)
    assert on_traversable(world).all()


def test_camera_stops_at_walls_not_at_goals():
    world = World([room()], WorldConfig(num_envs=1), seed=0)
    world.reset_poses([0], np.array([[2.0, 2.0, 0.0]]))
    world.set_goals(0, np.array([[4.0, 2.0]]))  # in front, between the robot and the wall
    scan = world.scan()
    mid = world.config.camera.num_rays // 2
    wall_x = 199 * CELL
    assert scan.depth[0, mid] == pytest.approx(wall_x - 2.0, abs=CELL)
    assert scan.hit_class[0, mid] == SemanticClass.WALL
    assert scan.goal_seen[0, 0]
    world.reset_poses([0], np.array([[2.0, 2.0, np.pi]]))  # facing away
    assert not world.scan().goal_seen[0, 0]


def test_goal_behind_a_wall_is_not_seen():
    classes = room().classes.copy()
    classes[:100, 100:103] = SemanticClass.WALL  # a wall at x ~ 3.3 m with a gap at the top
    scene = Scene("split", classes, traversable_from_classes(classes, CELL, 0.18), CELL)
    world = World([scene], WorldConfig(num_envs=1), seed=0)
    world.reset_poses([0], np.array([[4.5, 1.0, np.pi]]))  # facing the wall, goal behind it
    world.set_goals(0, np.array([[2.0, 1.0]]))
    scan = world.scan()
    assert scan.hit_class[0, 64] == SemanticClass.WALL
    assert scan.depth[0, 64] == pytest.approx(4.5 - 103 * CELL, abs=CELL)
    assert not scan.goal_seen[0, 0]
    world.reset_poses([0], np.array([[3.0, 1.0, np.pi]]))  # same side as the goal
    assert world.scan().goal_seen[0, 0]


def test_goal_distances_and_waypoint_bins_in_an_l_corridor():
    # a one-cell-wide L: row 25 from col 20 to 135, then col 135 up to row 140
    trav = np.zeros((160, 160), bool)
    trav[25, 20:136] = True
    trav[25:141, 135] = True
    classes = np.where(trav, SemanticClass.FREE, SemanticClass.WALL).astype(np.uint8)
    world = World([Scene("L", classes, trav, CELL)], WorldConfig(num_envs=1), seed=0)
    centre = lambda r, c: [(c + 0.5) * CELL, (r + 0.5) * CELL]
    world.reset_poses([0], np.array([[*centre(25, 20), 0.0]]))
    world.set_goals(0, np.array([centre(140, 135)]))
    # 115 + 115 cells of legs, the corner cut by one diagonal step: -2 + sqrt(2)
    assert world.goal_distances()[0, 0] == pytest.approx((230 - 2 + np.sqrt(2)) * CELL, abs=1e-4)
    xy, angle, bins = world.waypoint(np.array([0]))
    assert bins[0] == 0 and angle[0] == pytest.approx(0.0, abs=1e-9)  # straight ahead
    assert xy[0, 0] - world.pose[0, 0] == pytest.approx(0.5, abs=CELL)  # 0.5 m lookahead
    world.reset_poses([0], np.array([[*centre(60, 135), 0.0]]))  # vertical leg, facing +x
    _, angle, bins = world.waypoint(np.array([0]))
    assert bins[0] == 3 and angle[0] == pytest.approx(np.pi / 2, abs=1e-9)  # to the left
    world.reset_poses([0], np.array([[*centre(60, 135), -np.pi / 2]]))  # facing away
    assert world.waypoint(np.array([0]))[2][0] == 6
    world.reset_poses([0], np.array([[*centre(60, 135), np.pi]]))  # goal to the right
    assert world.waypoint(np.array([0]))[2][0] == 9


def test_buffers_grow_for_larger_scenes_and_reset_samples_free_space():
    small, big = room(60, 80), room(200, 300)
    world = World([small, big], WorldConfig(num_envs=4), seed=1)
    world.load_scenes(np.arange(4), np.array([0, 1, 0, 1]))
    assert world.classes.shape[1:] == (200, 300)
    world.reset_poses(np.arange(4))
    assert on_traversable(world).all()
    with pytest.raises(ValueError, match="not on traversable"):
        world.reset_poses([0], np.array([[0.0, 0.0, 0.0]]))


def test_same_seed_same_world():
    def roll(seed):
        w = World(PROCEDURAL, WorldConfig(num_envs=4), seed=seed)
        rng = np.random.default_rng(seed)
        for _ in range(100):
            w.step(rng.uniform(-1, 1, (4, 2)))
        return w.pose.copy(), w.scan().depth.copy()

    a, b = roll(5), roll(5)
    assert np.array_equal(a[0], b[0]) and np.array_equal(a[1], b[1])
    assert not np.array_equal(a[0], roll(6)[0])


def test_world_config_errors_name_the_key():
    with pytest.raises(ConfigError, match="world.robot.max_speed"):
        WorldConfig.from_dict({"robot": {"max_speed": 1.0}})
    with pytest.raises(ConfigError, match="world.num_envs must be int"):
        WorldConfig.from_dict({"num_envs": "many"})
    with pytest.raises(ConfigError, match="velocities must be > 0"):
        WorldConfig.from_dict({"robot": {"max_linear_mps": -0.5}})
    assert WorldConfig.from_dict({"num_envs": 3.0}).num_envs == 3


def test_large_batches_split_over_threads_give_the_same_steps_as_small_ones(monkeypatch):
    """The serial copy of each kernel (small batches) and the parallel one agree."""
    from mosab.sim import batched

    n = batched.PARALLEL_MIN_ENVS

    def rollout() -> tuple:
        world = World(PROCEDURAL, WorldConfig(num_envs=n), seed=3)
        acts = np.random.default_rng(0).uniform(-1, 1, (60, world.num_envs, 2))
        for a in acts:
            world.step(a)
            scan = world.scan()
        return world.pose.copy(), world.collision_count.copy(), scan.depth.copy(), scan.goal_seen.copy()

    split = rollout()
    monkeypatch.setattr(batched, "PARALLEL_MIN_ENVS", 10**9)
    serial = rollout()
    for a, b in zip(split, serial):
        np.testing.assert_array_equal(a, b)
