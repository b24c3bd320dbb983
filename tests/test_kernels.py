"""Motion and camera kernels on tiny hand-built maps."""
import math

import cv2
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from mosab.sim import kernels as K
from mosab.sim.scene import BLOCKS_RAY, NUM_CLASSES, SemanticClass

CELL = 0.05
WALL, SOFA, DOOR = int(SemanticClass.WALL), int(SemanticClass.SOFA), int(SemanticClass.DOOR)


def batch(grids, dtype=None):
    """Grids of different sizes -> ([N, Hmax, Wmax] padded with 0, h, w, origin 0)."""
    Hm, Wm = max(g.shape[0] for g in grids), max(g.shape[1] for g in grids)
    out = np.zeros((len(grids), Hm, Wm), dtype or grids[0].dtype)
    for n, g in enumerate(grids):
        out[n, :g.shape[0], :g.shape[1]] = g
    h = np.array([g.shape[0] for g in grids], np.int32)
    w = np.array([g.shape[1] for g in grids], np.int32)
    return out, h, w, np.zeros((len(grids), 2))


def move(pose, v, w, trav, h, w_, origin, dt=0.1, substeps=4, cell=CELL):
    N = pose.shape[0]
    collided, dist = np.zeros(N, bool), np.zeros(N)
    K.integrate_motion(pose, np.broadcast_to(np.asarray(v, float), (N,)).copy(),
                       np.broadcast_to(np.asarray(w, float), (N,)).copy(), dt, substeps,
                       trav, h, w_, origin, cell, collided, dist)
    return collided, dist


def cell_of(pose, cell=CELL):
    return int(math.floor(pose[1] / cell)), int(math.floor(pose[0] / cell))


def room(h=20, w=20):
    trav = np.zeros((h, w), bool)
    trav[1:-1, 1:-1] = True
    return trav


# -- motion -----------------------------------------------------------------------

@st.composite
def worlds(draw):
    h, w = draw(st.integers(3, 10)), draw(st.integers(3, 10))
    bits = draw(st.lists(st.booleans(), min_size=h * w, max_size=h * w))
    trav = np.array(bits, bool).reshape(h, w)
    free = np.argwhere(trav)
    if len(free) == 0:
        trav[0, 0] = True
        free = np.argwhere(trav)
    r, c = free[draw(st.integers(0, len(free) - 1))]
    fx, fy = draw(st.floats(0, 0.999)), draw(st.floats(0, 0.999))
    pose = [(c + fx) * CELL, (r + fy) * CELL, draw(st.floats(-math.pi, math.pi))]
    actions = draw(st.lists(st.tuples(st.floats(-1.0, 1.0), st.floats(-3.0, 3.0),
                                      st.sampled_from([0.1, 0.5, 1.0]), st.integers(1, 4)),
                            min_size=1, max_size=15))
    return trav, np.array([pose]), actions


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(worlds())
def test_robot_never_enters_blocked_cells(world):
    trav, pose, actions = world
    grid, h, w, origin = batch([trav])
    # 4-connected components: a diagonal step needs an open side, so the robot's
    # reachable cells are exactly its start cell's 4-component
    _, labels = cv2.connectedComponents(trav.astype(np.uint8), connectivity=4)
    start_label = labels[cell_of(pose[0])]
    for v, om, dt, sub in actions:
        before = pose.copy()
        collided, dist = move(pose, v, om, grid, h, w, origin, dt, sub)
        r, c = cell_of(pose[0])
        assert 0 <= r < trav.shape[0] and 0 <= c < trav.shape[1] and trav[r, c]
        assert labels[r, c] == start_label  # never jumps a wall, however long the step
        assert -math.pi < pose[0, 2] <= math.pi
        assert np.linalg.norm(pose[0, :2] - before[0, :2]) - 1e-9 <= dist[0] <= abs(v) * dt + 1e-9


def test_motion_is_deterministic_and_batched():
    grid, h, w, origin = batch([room(), room(12, 30)])
    actions = np.random.default_rng(1).uniform([-0.5, -1], [0.5, 1], (50, 2))
    runs = []
    for _ in range(2):
        pose = np.array([[0.5, 0.5, 0.3], [0.7, 0.3, -2.0]])
        for v, om in actions:
            move(pose, [v, v], [om, -om], grid, h, w, origin)
        runs.append(pose)
    np.testing.assert_array_equal(runs[0], runs[1])


def test_drive_into_wall_stops_at_it():
    trav = room(20, 20)
    trav[:, 15:] = False  # wall face at x = 0.75
    grid, h, w, origin = batch([trav])
    pose = np.array([[0.5, 0.52, 0.0]])
    for _ in range(20):
        collided, _ = move(pose, 0.5, 0.0, grid, h, w, origin)
    assert collided[0]
    assert 0.75 - 0.5 * 0.1 / 4 - 1e-9 <= pose[0, 0] < 0.75
    assert pose[0, 1] == pytest.approx(0.52) and pose[0, 2] == 0.0


def test_slides_along_a_wall_at_a_shallow_angle():
    trav = room(20, 40)
    trav[15:, :] = False  # wall face at y = 0.75
    grid, h, w, origin = batch([trav])
    yaw = math.radians(10)
    pose = np.array([[0.3, 0.7, yaw]])
    for _ in range(10):
        move(pose, 0.5, 0.0, grid, h, w, origin)
    x0, y0 = pose[0, 0], pose[0, 1]
    assert 0.74 < y0 < 0.75
    collided, dist = move(pose, 0.5, 0.0, grid, h, w, origin)
    assert collided[0]  # a slide counts as a collision
    assert pose[0, 1] == y0
    assert pose[0, 0] - x0 == pytest.approx(0.05 * math.cos(yaw), rel=0.05)
    assert dist[0] == pytest.approx(np.hypot(pose[0, 0] - x0, pose[0, 1] - y0), rel=1e-9)


def test_rotation_in_place_is_always_allowed():
    trav = np.zeros((3, 3), bool)
    trav[1, 1] = True  # a one-cell pocket
    grid, h, w, origin = batch([trav])
    pose = np.array([[0.075, 0.075, 3.0]])
    collided, dist = move(pose, 0.0, 1.0, grid, h, w, origin)
    assert not collided[0] and dist[0] == 0
    assert pose[0, 2] == pytest.approx(3.1)
    collided, dist = move(pose, 1.0, 1.0, grid, h, w, origin)
    assert collided[0]
    assert cell_of(pose[0]) == (1, 1) and pose[0, 2] == pytest.approx(3.2 - 2 * math.pi)


def test_exact_arc():
    grid, h, w, origin = batch([np.ones((200, 200), bool)])
    pose = np.array([[5.0, 5.0, 0.0]])
    move(pose, 0.5, 1.0, grid, h, w, origin, dt=math.pi, substeps=3)  # half a circle of radius 0.5
    np.testing.assert_allclose(pose[0], [5.0, 6.0, math.pi], atol=1e-12)


# -- camera -----------------------------------------------------------------------

def scan(classes, pose, fov=math.radians(60), R=5, max_range=3.0, offset=0.0,
         obj_xy=None, obj_r=None, cell=CELL):
    grid, h, w, origin = batch(classes if isinstance(classes, list) else [classes])
    N = grid.shape[0]
    obj_xy = np.zeros((N, 0, 2)) if obj_xy is None else np.asarray(obj_xy, float)
    obj_r = np.zeros(obj_xy.shape[:2]) if obj_r is None else np.asarray(obj_r, float)
    S = K.max_cells_per_ray(max_range, cell)
    out = dict(depth=np.zeros((N, R), np.float32), hit=np.zeros((N, R), np.int16),
               cells=np.zeros((N, R, S), np.int32), count=np.zeros((N, R), np.int16),
               seen=np.zeros(obj_xy.shape[:2], bool))
    K.cast_rays(np.asarray(pose, float), grid, h, w, origin, cell, BLOCKS_RAY, fov, R, max_range,
                offset, obj_xy, obj_r, np.ones(obj_xy.shape[:2], bool),
                out["depth"], out["hit"], out["cells"], out["count"], out["seen"])
    out["grid"], out["h"], out["w"] = grid, h, w
    return out


def walled_room(h=40, w=40):
    cls = np.full((h, w), WALL, np.uint8)
    cls[1:-1, 1:-1] = 0
    return cls


def test_ray_stops_at_wall_and_passes_doors():
    cls = walled_room()
    cls[20, 30] = DOOR  # on the centre ray; does not block
    out = scan(cls, [[1.0, 1.0, 0.0]])
    assert out["depth"][0, 2] == pytest.approx(1.95 - 1.0, abs=1e-6)
    assert out["hit"][0, 2] == WALL
    cls[20, 30] = SOFA
    out = scan(cls, [[1.0, 1.0, 0.0]], offset=0.1)
    assert out["depth"][0, 2] == pytest.approx(1.5 - 1.1, abs=1e-6) and out["hit"][0, 2] == SOFA


def test_ray_order_and_max_range():
    cls = np.zeros((200, 200), np.uint8)
    cls[110:, 90:116] = SOFA  # to the robot's left (+y)
    out = scan(cls, [[5.0, 5.0, 0.0]], fov=math.radians(90), R=3, max_range=2.0)
    assert out["hit"][0, 0] == SOFA and out["depth"][0, 0] == pytest.approx(0.5 * math.sqrt(2), abs=1e-6)
    assert out["hit"][0, 2] == -1 and out["depth"][0, 2] == pytest.approx(2.0)


def test_target_disc_seen_and_rays_continue():
    cls = walled_room()
    cls[:, 30] = WALL  # wall face at x = 1.5
    out = scan(cls, [[1.0, 1.0, 0.0]], obj_xy=[[[1.3, 1.0], [1.8, 1.0], [1.3, 1.6]]],
               obj_r=[[0.1, 0.1, 0.1]])
    assert out["depth"][0, 2] == pytest.approx(0.5, abs=1e-6)  # the target does not block
    assert out["seen"][0].tolist() == [True, False, False]  # behind the wall / outside the view


def test_out_of_extent_is_a_wall_per_env():
    small, big = np.zeros((10, 10), np.uint8), np.zeros((10, 80), np.uint8)
    out = scan([small, big], [[0.2, 0.25, 0.0], [0.2, 0.25, 0.0]], R=1, max_range=3.0)
    assert out["hit"][0, 0] == K.OUT_OF_EXTENT_CLASS and out["depth"][0, 0] == pytest.approx(0.3)
    assert out["hit"][1, 0] == -1
    assert out["count"][0, 0] == 6  # cells (5, 4..9), the outside is not listed


def test_camera_inside_a_blocking_cell():
    cls = walled_room(10, 10)
    out = scan(cls, [[0.02, 0.2, 0.0]], R=1)
    assert out["depth"][0, 0] == 0 and out["hit"][0, 0] == WALL and out["count"][0, 0] == 1


def test_no_ray_through_a_diagonal_corner_gap():
    cls = np.zeros((40, 40), np.uint8)
    for i in range(40):
        cls[i, 39 - i] = WALL  # anti-diagonal: cells touch only at corners
    # exactly through a corner: from the centre of (10, 10) at 45 deg
    pose = [[10.5 * CELL, 10.5 * CELL, math.pi / 4]]
    out = scan(cls, pose, R=1, max_range=5.0)
    assert out["hit"][0, 0] == WALL and out["depth"][0, 0] == pytest.approx(9.5 * math.sqrt(2) * CELL)
    r, c = np.divmod(out["cells"][0, 0, out["count"][0, 0] - 1], 40)
    assert r + c == 39 and cls[r, c] == WALL
    rng = np.random.default_rng(0)
    poses = np.column_stack([rng.uniform(0.05, 0.9, 64), rng.uniform(0.05, 0.9, 64),
                             rng.uniform(-math.pi, math.pi, 64)])
    poses = poses[(poses[:, 0] + poses[:, 1]) / CELL < 38]
    out = scan([cls] * len(poses), poses, R=33, max_range=5.0)
    for n in range(len(poses)):
        for j in range(33):
            rc = np.divmod(out["cells"][n, j, :out["count"][n, j]], 40)
            assert (rc[0] + rc[1] <= 39).all()  # never beyond the diagonal wall


def segment_meets_cell(p, q, r, c, cell=CELL, eps=1e-6):
    """Does segment p->q touch the (slightly grown) box of cell (r, c)?"""
    lo, hi = np.array([c, r]) * cell - eps, np.array([c + 1, r + 1]) * cell + eps
    d = q - p
    t0, t1 = 0.0, 1.0
    for a in range(2):
        if abs(d[a]) < 1e-15:
            if not lo[a] <= p[a] <= hi[a]:
                return False
            continue
        ta, tb = sorted(((lo[a] - p[a]) / d[a], (hi[a] - p[a]) / d[a]))
        t0, t1 = max(t0, ta), min(t1, tb)
    return t0 <= t1


def test_out_cells_are_the_traversed_cells_ending_at_the_hit():
    rng = np.random.default_rng(3)
    cls = walled_room(60, 60)
    cls[rng.random((60, 60)) < 0.04] = SOFA
    poses = np.column_stack([rng.uniform(0.1, 2.9, 16), rng.uniform(0.1, 2.9, 16),
                             rng.uniform(-math.pi, math.pi, 16)])
    fov, R, rng_m = math.radians(79), 31, 2.0
    out = scan([cls] * 16, poses, fov=fov, R=R, max_range=rng_m)
    S = out["cells"].shape[2]
    for n in range(16):
        for j in range(R):
            cnt = out["count"][n, j]
            assert 1 <= cnt <= S
            r, c = np.divmod(out["cells"][n, j, :cnt].astype(int), 60)
            steps = np.abs(np.diff(np.stack([r, c]), axis=1))
            assert (steps.max(axis=0) == 1).all()  # 4- or 8-adjacent, never repeated
            assert not BLOCKS_RAY[cls[r[:-1], c[:-1]]].any()
            hit = out["hit"][n, j]
            assert (hit >= 0) == bool(BLOCKS_RAY[cls[r[-1], c[-1]]])
            if hit >= 0:
                assert cls[r[-1], c[-1]] == hit
            ang = poses[n, 2] + fov / 2 - j * fov / (R - 1)
            p = poses[n, :2]
            q = p + out["depth"][n, j] * np.array([math.cos(ang), math.sin(ang)])
            assert all(segment_meets_cell(p, q, ri, ci) for ri, ci in zip(r, c))


def test_max_cells_per_ray_bound_is_respected():
    cls = np.zeros((400, 400), np.uint8)
    for ang in np.linspace(0, 2 * math.pi, 73):
        out = scan(cls, [[10.0, 10.0, ang]], R=1, max_range=5.6, cell=0.033)
        assert out["count"][0, 0] < out["cells"].shape[2]


def test_ray_objects_nearest_visible():
    cls = walled_room()
    pose = np.array([[1.0, 1.0, 0.0]])
    obj = np.array([[[1.5, 1.0], [1.3, 1.0], [1.3, 1.4]]])
    rad = np.array([[0.1, 0.1, 0.1]])
    out = scan(cls, pose, obj_xy=obj, obj_r=rad)
    idx, dep = np.zeros((1, 5), np.int16), np.zeros((1, 5), np.float32)
    K.ray_objects(pose, math.radians(60), 5, 0.0, obj, rad, np.ones((1, 3), bool), out["depth"], idx, dep)
    assert idx[0, 2] == 1 and dep[0, 2] == pytest.approx(0.2, abs=1e-6)
    assert idx[0, 4] == -1 and dep[0, 4] == out["depth"][0, 4]


def test_blocks_ray_table_shape():
    assert BLOCKS_RAY.shape == (NUM_CLASSES,) and not BLOCKS_RAY[DOOR] and BLOCKS_RAY[WALL]


def test_tiny_turn_rates_do_not_lengthen_the_step():
    """Found by hypothesis: with w ~ 6e-8 rad/s the radius form of the arc
    (r ~ 1.7e7 m) cancelled to a step longer than v * dt."""
    trav = np.zeros((5, 5), bool)
    trav[4, 3:] = True
    grid, h, w, origin = batch([trav])
    pose = np.array([[0.15, 0.2, 1.0]])
    move(pose, 0.0, -1.0, grid, h, w, origin, 0.5, 1)
    before = pose.copy()
    _, dist = move(pose, 1.0, 5.960464477539063e-08, grid, h, w, origin, 0.1, 2)
    assert np.linalg.norm(pose[0, :2] - before[0, :2]) - 1e-12 <= dist[0] <= 0.1 + 1e-12
