"""Geodesic fields, batched queries and tours on tiny hand-built maps."""
import itertools
import math

import cv2
import numpy as np
import pytest

from mosab.sim import geodesic as geo

CELL = 0.05


def open_grid(h, w):
    return np.ones((h, w), bool)


def centre(rc, cell=CELL, origin=(0.0, 0.0)):
    return np.array([origin[0] + (rc[1] + 0.5) * cell, origin[1] + (rc[0] + 0.5) * cell])


def batch1(grid):
    """One grid as a 1-env batch: (grid[None], h, w, origin)."""
    H, W = grid.shape
    return grid[None], np.array([H], np.int32), np.array([W], np.int32), np.zeros((1, 2))


# -- distance_field -------------------------------------------------------------

def test_straight_corridor():
    trav = np.zeros((3, 12), bool)
    trav[1] = True
    f = geo.distance_field(trav, np.array([[1, 0]]), CELL)
    assert f.dtype == np.float32 and f.shape == trav.shape
    np.testing.assert_allclose(f[1], np.arange(12) * CELL, rtol=1e-6)
    assert np.isinf(f[0]).all() and np.isinf(f[2]).all()


def test_l_corridor_cuts_the_corner_through_the_open_side():
    trav = np.zeros((11, 10), bool)
    trav[1, 1:9] = True  # leg along x
    trav[1:10, 8] = True  # leg along y
    f = geo.distance_field(trav, np.array([[1, 1]]), CELL)
    # (1,1)->(1,7): 6, diagonal past the open corner cell (1,8) to (2,8): sqrt 2, then 7 down
    assert f[9, 8] == pytest.approx((13 + math.sqrt(2)) * CELL, rel=1e-6)
    assert f[1, 8] == pytest.approx(7 * CELL, rel=1e-6)


def test_no_diagonal_through_a_point_contact():
    trav = np.zeros((2, 2), bool)
    trav[0, 0] = trav[1, 1] = True
    f = geo.distance_field(trav, np.array([[0, 0]]), CELL)
    assert np.isinf(f[1, 1])


def test_wall_with_gap_and_disconnected_pocket():
    trav = open_grid(11, 11)
    trav[:, 5] = False
    trav[9, 5] = True  # the gap
    trav[0:3, 8] = False  # pocket in the corner (rows 0-1, cols 9-10) walled off
    trav[2, 8:] = False
    f = geo.distance_field(trav, np.array([[5, 0]]), CELL)
    octile = 1 + 4 * math.sqrt(2)  # (5,0)->(9,5) and (9,5)->(5,10): 5 across, 4 down
    assert f[5, 10] == pytest.approx(2 * octile * CELL, rel=1e-6)
    assert np.isinf(f[0:2, 9:]).all()
    assert np.isinf(f[~trav]).all()


def test_16_connectivity_is_closer_to_euclidean():
    trav = open_grid(60, 60)
    r, c = 20, 35  # ~30 deg from the source at the corner
    euclid = math.hypot(r, c) * CELL
    err = {k: geo.distance_field(trav, np.array([[0, 0]]), CELL, connectivity=k)[r, c] / euclid - 1
           for k in (8, 16)}
    assert 0 <= err[16] < err[8]
    assert err[8] < 0.085 and err[16] < 0.028


def test_knight_move_needs_both_passed_cells():
    trav = open_grid(2, 3)
    trav[0, 1] = False  # blocks the knight (0,0)->(1,2) and the diagonal via (0,1)
    f = geo.distance_field(trav, np.array([[0, 0]]), 1.0, connectivity=16)
    assert f[1, 2] == pytest.approx(1 + math.sqrt(2))  # down, then diagonal past open (1,1)


def reference_field(trav, src, conn, weight):
    """Plain heapq Dijkstra over explicit moves, the rules written out again."""
    import heapq
    H, W = trav.shape
    is_open = lambda r, c: 0 <= r < H and 0 <= c < W and trav[r, c]
    moves = [(dr, dc) for dr in range(-2, 3) for dc in range(-2, 3)
             if (dr, dc) != (0, 0) and (max(abs(dr), abs(dc)) == 1 or (conn == 16 and {abs(dr), abs(dc)} == {1, 2}))]
    dist = np.full((H, W), np.inf)
    dist[src] = 0.0
    queue = [(0.0, src)]
    while queue:
        d, (r, c) = heapq.heappop(queue)
        if d > dist[r, c]:
            continue
        for dr, dc in moves:
            rr, cc = r + dr, c + dc
            if not is_open(rr, cc):
                continue
            if abs(dr) == abs(dc) == 1 and not (is_open(r, cc) or is_open(rr, c)):
                continue
            if abs(dr) + abs(dc) == 3:
                a, b = ((r, c + dc // 2), (rr, c + dc // 2)) if abs(dc) == 2 else ((r + dr // 2, c), (r + dr // 2, cc))
                if not (is_open(*a) and is_open(*b)):
                    continue
            nd = d + math.hypot(dr, dc) * 0.5 * (weight[r, c] + weight[rr, cc])
            if nd < dist[rr, cc]:
                dist[rr, cc] = nd
                heapq.heappush(queue, (nd, (rr, cc)))
    return dist


@pytest.mark.parametrize("seed", range(6))
def test_matches_reference_dijkstra_on_random_maps(seed):
    rng = np.random.default_rng(seed)
    trav = rng.random((14, 17)) > (0.15 if seed % 2 else 0.35)
    src = tuple(np.argwhere(trav)[0])
    clr = clearance(trav)
    for conn in (8, 16):
        for penalty in (0.0, 3.0):
            weight = 1 + penalty * np.maximum(0, 0.1 - clr) / 0.1
            want = reference_field(trav, src, conn, weight) * CELL
            got = geo.distance_field(trav, np.array([src]), CELL, clr, 0.1, penalty, conn)
            np.testing.assert_allclose(got, want, rtol=1e-6)


@pytest.mark.parametrize("seed", range(6))
def test_a_horizon_keeps_the_field_exact_up_to_the_robots_distance_plus_the_slack(seed):
    rng = np.random.default_rng(seed)
    trav = rng.random((40, 50)) > 0.25
    cells = np.argwhere(trav)
    src, robot = cells[rng.integers(len(cells), size=2)]
    clr = clearance(trav)
    full = geo.distance_field(trav, np.array([src]), CELL, clr, 0.1, 3.0)
    slack = 0.3
    got = geo.distance_field(trav, np.array([src]), CELL, clr, 0.1, 3.0, horizon_rc=tuple(robot), horizon_slack_m=slack)
    limit = full[tuple(robot)] + slack
    if not np.isfinite(limit):  # the robot is out of reach: the whole field, as without a horizon
        np.testing.assert_array_equal(got, full)
        return
    near, far = full <= limit - 1e-4, full > limit + 1e-4
    np.testing.assert_array_equal(got[near], full[near])  # exact wherever a planner downhill of the robot reads
    assert np.all(np.isinf(got[far])) and far.any() == (np.isfinite(full) & ~near).any()
    assert np.array_equal(geo.distance_field(trav, np.array([src]), CELL, clr, 0.1, 3.0, horizon_rc=tuple(robot),
                                             horizon_slack_m=math.inf), full)


def test_bad_connectivity_and_sources_raise():
    with pytest.raises(ValueError):
        geo.distance_field(open_grid(3, 3), np.array([[0, 0]]), CELL, connectivity=4)
    with pytest.raises(ValueError):
        geo.distance_field(open_grid(3, 3), np.array([[3, 0]]), CELL)


def clearance(trav, cell=CELL):
    return (cv2.distanceTransform(trav.astype(np.uint8), cv2.DIST_L2, 5) * cell).astype(np.float32)


def trace(field, trav, start_rc, cell=CELL, max_steps=10_000):
    """Cells visited by repeated one-cell waypoints from start to the target."""
    grid, h, w, origin = batch1(trav)
    pose = np.array([[*centre(start_rc, cell), 0.0]])
    path = [tuple(start_rc)]
    for _ in range(max_steps):
        wp, reached = geo.waypoint(field[None, None], np.zeros(1, np.int64), grid, h, w, origin, cell, pose, 0.5 * cell)
        pose[0, :2] = wp[0]
        path.append((int(wp[0, 1] // cell), int(wp[0, 0] // cell)))
        if reached[0]:
            return path
    raise AssertionError("waypoints never reached the target")


def test_clearance_penalty_keeps_off_walls_but_uses_a_narrow_door():
    trav = np.zeros((30, 60), bool)
    trav[1:-1, 1:-1] = True
    trav[1:-1, 40] = False
    trav[3:5, 40] = True  # a 2-cell door near the bottom wall
    clr = clearance(trav)
    src = np.array([[1, 5]])
    plain = geo.distance_field(trav, src, CELL)
    pen = geo.distance_field(trav, src, CELL, clr, margin_m=0.2, penalty=4.0)
    assert np.isfinite(pen[trav]).all()  # the door is still passable
    assert (pen[trav] >= plain[trav] - 1e-6).all()
    path_plain = trace(plain, trav, (1, 35))
    path_pen = trace(pen, trav, (1, 35))
    assert max(r for r, _ in path_plain) == 1  # hugs the wall
    assert max(r for r, _ in path_pen) >= 4  # keeps ~margin away where it can
    path_door = trace(pen, trav, (10, 55))
    assert any(c == 40 for _, c in path_door) and path_door[-1] == (1, 5)


def test_non_traversable_source_is_seeded():
    trav = open_grid(5, 5)
    trav[2, 2] = False
    f = geo.distance_field(trav, np.array([[2, 2]]), CELL)
    assert f[2, 2] == 0 and f[2, 3] == pytest.approx(CELL)


# -- batched queries ----------------------------------------------------------

def test_fields_for_targets_and_lookup_batched():
    trav_a, trav_b = open_grid(10, 20), open_grid(16, 8)
    Hm, Wm, K = 16, 20, 2
    fields = np.empty((2, K, Hm, Wm), np.float32)
    geo.fields_for_targets(trav_a, [np.array([0, 0]), np.array([[9, 19]])], CELL, out=fields[0])
    geo.fields_for_targets(trav_b, [np.array([15, 0])], CELL, out=fields[1])
    assert np.isinf(fields[0, :, 10:]).all() and np.isinf(fields[1, 1]).all()
    h, w = np.array([10, 16], np.int32), np.array([20, 8], np.int32)
    origin = np.array([[0.0, 0.0], [1.0, -2.0]])
    pose = np.array([[*centre((0, 5)), 0.0], [*centre((15, 3), origin=origin[1]), 0.0]])
    d = geo.lookup(fields, h, w, origin, CELL, pose)
    assert d.shape == (2, 2) and d.dtype == np.float32
    assert d[0, 0] == pytest.approx(5 * CELL, rel=1e-5)
    assert d[1, 0] == pytest.approx(3 * CELL, rel=1e-5)
    assert np.isinf(d[1, 1])
    # continuous inside a cell: a quarter cell closer to the target
    pose[0, 0] -= 0.25 * CELL
    assert geo.lookup(fields, h, w, origin, CELL, pose)[0, 0] == pytest.approx(4.75 * CELL, rel=1e-5)


def test_waypoint_lookahead_on_open_grid():
    trav = open_grid(60, 60)
    field = geo.distance_field(trav, np.array([[30, 59]]), CELL)
    grid, h, w, origin = batch1(trav)
    pose = np.array([[*centre((30, 10)), 0.0]])
    wp, reached = geo.waypoint(field[None, None], np.zeros(1, np.int64), grid, h, w, origin, CELL, pose, 0.5)
    assert np.linalg.norm(wp[0] - pose[0, :2]) == pytest.approx(0.5, abs=1e-9)
    assert wp[0, 1] == pytest.approx(pose[0, 1]) and not reached[0]
    # diagonal: whole steps of sqrt(2) cells until >= 0.5 m
    field = geo.distance_field(trav, np.array([[59, 59]]), CELL)
    pose = np.array([[*centre((10, 10)), 0.0]])
    wp, _ = geo.waypoint(field[None, None], np.zeros(1, np.int64), grid, h, w, origin, CELL, pose, 0.5)
    walked = np.linalg.norm(wp[0] - centre((10, 10)))
    assert 0.5 <= walked < 0.5 + math.sqrt(2) * CELL
    # target within the lookahead: the waypoint is the target
    pose = np.array([[*centre((30, 55)), 0.0]])
    field = geo.distance_field(trav, np.array([[30, 59]]), CELL)
    wp, reached = geo.waypoint(field[None, None], np.zeros(1, np.int64), grid, h, w, origin, CELL, pose, 0.5)
    assert reached[0] and np.allclose(wp[0], centre((30, 59)))


def test_waypoint_off_grid_or_unreachable_returns_pose():
    trav = open_grid(5, 5)
    field = np.full((5, 5), np.inf, np.float32)
    grid, h, w, origin = batch1(trav)
    pose = np.array([[0.1, 0.1, 0.0]])
    wp, reached = geo.waypoint(field[None, None], np.zeros(1, np.int64), grid, h, w, origin, CELL, pose)
    assert np.allclose(wp, pose[:, :2]) and not reached[0]


@pytest.mark.parametrize("yaw", [0.0, 1.0, -2.5])
def test_waypoint_bins(yaw):
    pose = np.tile([1.0, 2.0, yaw], (4, 1))
    rel = np.array([0.0, np.pi / 2, np.pi, -np.pi / 2])
    wp = pose[:, :2] + np.stack([np.cos(yaw + rel), np.sin(yaw + rel)], -1)
    angle, b = geo.waypoint_bin(wp, pose, 12)
    np.testing.assert_array_equal(b, [0, 3, 6, 9])
    np.testing.assert_allclose(np.abs(angle), np.abs(rel), atol=1e-9)
    assert (angle > -np.pi).all() and (angle <= np.pi).all()
    # bin 0 spans +-15 deg around straight ahead
    rel = np.array([0.25, 0.27, -0.25, -0.27])
    wp = pose[:, :2] + np.stack([np.cos(yaw + rel), np.sin(yaw + rel)], -1)
    np.testing.assert_array_equal(geo.waypoint_bin(wp, pose)[1], [0, 1, 0, 11])


def test_path_length():
    trav = open_grid(5, 30)
    trav[0:4, 15] = False
    a, b = centre((0, 2)), centre((0, 28))
    # through the gap at (4, 15): twice 13 across and 4 down
    assert geo.path_length(trav, a, b, CELL) == pytest.approx((18 + 8 * math.sqrt(2)) * CELL, rel=1e-6)
    assert geo.path_length(trav, a, [10.0, 10.0], CELL) == math.inf


# -- tours ----------------------------------------------------------------------

def line_case(xs):
    xs = np.asarray(xs, float)
    return np.abs(xs), np.abs(xs[:, None] - xs[None, :])


def test_greedy_worse_than_optimal_on_a_line():
    d0, D = line_case([-1.2, 1.0, 3.0])
    g_len, g_order = geo.greedy_tour(d0, D)
    o_len, o_order = geo.shortest_tour(d0, D)
    assert g_order == (1, 2, 0) and g_len == pytest.approx(1 + 2 + 4.2)
    assert o_order == (0, 1, 2) and o_len == pytest.approx(1.2 + 2.2 + 2)


def test_shortest_tour_matches_brute_force():
    rng = np.random.default_rng(0)
    pts = rng.uniform(0, 5, (6, 2))
    d0 = np.linalg.norm(pts[1:] - pts[0], axis=1)
    D = np.linalg.norm(pts[1:, None] - pts[None, 1:], axis=-1)
    length, order = geo.shortest_tour(d0, D)
    best = min(d0[p[0]] + sum(D[p[i], p[i + 1]] for i in range(4)) for p in itertools.permutations(range(5)))
    assert length == pytest.approx(best)
    assert sorted(order) == list(range(5))
    assert geo.greedy_tour(d0, D)[0] >= length - 1e-12
    assert geo.shortest_tour(np.zeros(0), np.zeros((0, 0))) == (0.0, ())


def test_leg_distances():
    trav = open_grid(5, 20)
    tg = [(2, 5), (2, 15)]
    fields = geo.fields_for_targets(trav, [np.array(t) for t in tg], CELL)
    d0, D = geo.leg_distances(fields, centre((2, 0)), np.array([centre(t) for t in tg]), CELL)
    np.testing.assert_allclose(d0, [5 * CELL, 15 * CELL], rtol=1e-5)
    np.testing.assert_allclose(D, [[0, 10 * CELL], [10 * CELL, 0]], rtol=1e-5)
