"""The batched world: motion never enters obstacles, the camera, goals and labels."""
from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings, strategies as st

from conftest import SHARED_SCENES, config_error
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
    from mosab.sim.world import GeodesicConfig

    world = World([Scene("L", classes, trav, CELL)], WorldConfig(num_envs=1, geodesic=GeodesicConfig(label="grid")),
                  seed=0)
    centre = lambda r, c: [(c + 0.5) * CELL, (r + 0.5) * CELL]
    world.reset_poses([0], np.array([[*centre(25, 20), 0.0]]))
    world.set_goals(0, np.array([centre(140, 135)]))
    # 115 + 115 cells of legs, the corner cut by one diagonal step: -2 + sqrt(2)
    assert world.goal_distances()[0, 0] == pytest.approx((230 - 2 + np.sqrt(2)) * CELL, abs=1e-4)
    xy, angle, bins = world.waypoint(np.array([0]))
    assert bins[0] == 0 and angle[0] == pytest.approx(0.0, abs=1e-9)  # straight ahead
    assert xy[0, 0] - world.pose[0, 0] == pytest.approx(0.5, abs=CELL)  # grid: 0.5 m lookahead
    sight = World([Scene("L", classes, trav, CELL)], WorldConfig(num_envs=1), seed=0)
    sight.reset_poses([0], world.pose.copy())
    sight.set_goals(0, np.array([centre(140, 135)]))
    xy, angle, _ = sight.waypoint(np.array([0]))
    assert angle[0] == pytest.approx(0.0, abs=1e-9)  # sight: the corner, 115 cells ahead (within a stride)
    assert xy[0, 0] - sight.pose[0, 0] == pytest.approx(115 * CELL, abs=4 * CELL)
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
    assert config_error("world.robot.max_linear_mps=-0.5").startswith("world config: robot velocities must be > 0")
    assert config_error("world.geodesic.connectivity=4") == "world config: geodesic.connectivity must be 8 or 16"
    assert config_error("obs.fine_px=4") == "obs: crop sizes must be >= 8 px and extents > 0 m"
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


def _rotated_labels(label: str, rotations: int = 12, placements: int = 40, seed: int = 0) -> np.ndarray:
    """Angle errors (deg) between the label in a room with a doorway and the label in
    the same room rotated by an arbitrary angle (robot and target rotated along)."""
    import cv2

    from mosab.sim.world import GeodesicConfig

    S, rng = 260, np.random.default_rng(seed)
    base = np.full((S, S), SemanticClass.WALL, np.uint8)
    base[40:S - 40, 40:S - 40] = SemanticClass.FREE
    base[40:S - 40, 120:124] = SemanticClass.WALL  # a wall across the room ...
    base[70:100, 120:124] = SemanticClass.FREE  # ... with a 1 m door

    def labels(classes, xy, yaw, target):
        world = World([Scene("r", classes, traversable_from_classes(classes, CELL, 0.18), CELL)],
                      WorldConfig(num_envs=len(yaw), geodesic=GeodesicConfig(label=label)), seed=0)
        world.load_scenes(np.arange(len(yaw)), np.zeros(len(yaw), np.int64))
        world.reset_poses(np.arange(len(yaw)), np.concatenate([xy, yaw[:, None]], 1))
        for i in range(len(yaw)):
            world.set_goals(i, target[i:i + 1])
        return world.waypoint(np.zeros(len(yaw), np.int64))[1]

    errors = []
    for deg in rng.uniform(0, 360, rotations):
        M = cv2.getRotationMatrix2D((S / 2, S / 2), deg, 1.0)  # image rotation: -deg in (col, row) axes
        turned = cv2.warpAffine(base, M, (S, S), flags=cv2.INTER_NEAREST, borderValue=int(SemanticClass.WALL))
        # placements 0.12 m clear of the robot's free space in both rasters (edges differ by a cell)
        clear = [traversable_from_classes(c, CELL, 0.30) for c in (base, turned)]
        pts = []
        while len(pts) < placements:
            p, q = rng.uniform(0, S, (2, 2))
            P, Q = (M @ np.array([*p, 1.0]), M @ np.array([*q, 1.0]))
            inside = all(0 <= v.min() and v.max() < S for v in (P, Q))
            if inside and all(g[int(a[1]), int(a[0])] for g, pair in zip(clear, ((p, q), (P, Q))) for a in pair) \
                    and np.hypot(*(p - q)) > 30:
                pts.append((p, q, P, Q))
        p, q, P, Q = (np.array([t[i] for t in pts]) * CELL for i in range(4))
        yaw = rng.uniform(-np.pi, np.pi, placements)
        a0 = labels(base, p, yaw, q)
        a1 = labels(turned, P, yaw - np.radians(deg), Q)
        errors.append(np.degrees(np.abs(np.angle(np.exp(1j * (a0 - a1))))))
    return np.concatenate(errors)


def test_the_sight_label_rotates_with_the_scene():
    """Rotate a room by arbitrary angles: the default label turns with it, within half
    a 30-degree bin (a grid-quantised door jamb may shift a corner by a cell), while
    the grid walk's label does not."""
    sight = _rotated_labels("sight")
    assert np.mean(sight <= 15.0) >= 0.98 and np.median(sight) < 1.0, np.sort(sight)[-10:]
    grid = _rotated_labels("grid")
    assert np.mean(grid > 15.0) > 0.3  # the instrument can tell the two apart


def test_the_sight_label_points_straight_at_a_target_in_open_space():
    """Empty room, 72 robot headings, target 2.5 m away at a fixed bearing: one bin."""
    from mosab.sim.world import GeodesicConfig

    scene, n = room(300, 300), 72
    for label, spread in (("sight", 1e-6), ("grid", 25.0)):
        world = World([scene], WorldConfig(num_envs=n, geodesic=GeodesicConfig(label=label)), seed=0)
        world.load_scenes(np.arange(n), np.zeros(n, np.int64))
        yaw = np.linspace(-np.pi, np.pi, n, endpoint=False)
        robot = np.tile([5.0, 5.0], (n, 1))
        world.reset_poses(np.arange(n), np.concatenate([robot, yaw[:, None]], 1))
        for i in range(n):
            world.set_goals(i, robot[i:i + 1] + 2.5 * np.array([[np.cos(yaw[i] + 0.7), np.sin(yaw[i] + 0.7)]]))
        _, angle, bins = world.waypoint(np.zeros(n, np.int64))
        if label == "sight":
            np.testing.assert_allclose(angle, 0.7, atol=spread)
            assert set(bins.tolist()) == {1}
        else:
            assert np.degrees(np.ptp(angle)) > spread  # the grid walk's label depends on the world frame
