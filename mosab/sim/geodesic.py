"""Geodesic distances on traversability grids: Dijkstra distance fields, batched
per-step queries (distance to each target, a path-following waypoint) and
exact tours for SPL.

Fields are metres, float32, ``np.inf`` where unreachable or not traversable.
Moves follow the grid corner rule of :mod:`mosab.sim.kernels`: a diagonal
step needs at least one of its two side cells traversable (the robot centre can
cut the corner through it, but not squeeze through a point contact), and a
16-connectivity knight step (length sqrt 5) needs both cells it passes by.

Fields are built at reset time (one Dijkstra per target, a Python loop over
targets is fine there); the per-step queries are batched numba kernels over
the world's ``[N, ..., Hmax, Wmax]`` buffers (see :mod:`mosab.sim.kernels` for
the layout).
"""
from __future__ import annotations

import itertools
import math
from typing import Sequence

import numpy as np
from numba import njit, prange

from mosab.sim.batched import batched_kernel
from mosab.sim.kernels import _open, segment_free

_SQRT2 = math.sqrt(2.0)
_PAD = 2  # border of blocked cells around a grid, so moves need no bounds checks
#: Move side rules: none, at least one side cell open, both open.
_FREE, _ANY, _BOTH = 0, 1, 2
#: Value of ``ok`` (open cells) for an open cell whose 8 neighbours are open too.
_OPEN_RING = 2
#: Cells of path between two line-of-sight checks of the sight label.
_SIGHT_STRIDE = 3.0


def _moves(connectivity: int) -> list[tuple[int, int, float, tuple[int, int], tuple[int, int], int]]:
    """(dr, dc, length in cells, side cell 1, side cell 2, side rule) per move."""
    moves = []
    for dr, dc in ((-1, 0), (1, 0), (0, -1), (0, 1)):
        moves.append((dr, dc, 1.0, (0, 0), (0, 0), _FREE))
    for dr, dc in ((-1, -1), (-1, 1), (1, -1), (1, 1)):
        moves.append((dr, dc, _SQRT2, (0, dc), (dr, 0), _ANY))
    if connectivity == 16:
        for dr, dc in itertools.product((-2, -1, 1, 2), repeat=2):
            if abs(dr) == abs(dc):
                continue
            if abs(dc) == 2:  # the segment passes through (0, dc/2) and (dr, dc/2)
                sides = ((0, dc // 2), (dr, dc // 2))
            else:
                sides = ((dr // 2, 0), (dr // 2, dc))
            moves.append((dr, dc, math.sqrt(5.0), sides[0], sides[1], _BOTH))
    elif connectivity != 8:
        raise ValueError(f"connectivity must be 8 or 16, got {connectivity}")
    return moves


# -- Dijkstra -----------------------------------------------------------------
# A 4-ary min-heap of int64 keys packing (float32 distance bits << 32 | cell):
# one array, one integer compare per child, and half as deep as a binary heap
# (1.6x faster here).  Non-negative float32 bit patterns sort like the floats.
# The float32 key only orders the queue; distances stay float64, and a node
# whose dist improves is pushed again (lazy deletion), so results are exact.

@njit(cache=True)
def _key(d, cell):
    return (np.int64(np.float32(d).view(np.int32)) << 32) | cell


@njit(cache=True)
def _heap_push(heap, size, key):
    i = size
    while i > 0:
        p = (i - 1) >> 2
        if heap[p] <= key:
            break
        heap[i] = heap[p]
        i = p
    heap[i] = key
    return size + 1


@njit(cache=True)
def _heap_pop(heap, size):
    """Remove the minimum; returns (key, new size)."""
    top = heap[0]
    size -= 1
    last = heap[size]
    i = 0
    while True:
        first = 4 * i + 1
        if first >= size:
            break
        best, best_key = first, heap[first]
        for ch in range(first + 1, min(first + 4, size)):
            if heap[ch] < best_key:
                best, best_key = ch, heap[ch]
        if best_key >= last:
            break
        heap[i] = best_key
        i = best
    heap[i] = last
    return top, size


@njit(cache=True)
def _settle(heap, size, dist, ok, weight, offs, lens, side1, side2, rule, stop, slack, limit):
    """Run Dijkstra until the queue is empty or might overflow ``heap``;
    returns the queue size, or -1 past the horizon: once cell ``stop`` is
    settled at d, ``limit[0]`` becomes d + ``slack`` and the first cell popped
    beyond it ends the search.  Kept apart from the growth in :func:`_dijkstra`:
    a heap array reassigned inside the hot loop costs reference counting on
    every iteration (2x slower)."""
    n_moves = offs.shape[0]
    cap = heap.shape[0]
    mask = np.int64(0xFFFFFFFF)
    while size > 0 and size + n_moves <= cap:
        top, size = _heap_pop(heap, size)
        u = top & mask
        d = dist[u]
        if top > _key(d, u):
            continue  # stale entry
        if d > limit[0]:
            return -1  # every cell still queued is farther
        if u == stop:
            limit[0] = d + slack
        wu = weight[u]
        open_ring = ok[u] == _OPEN_RING  # then every side rule holds
        for m in range(n_moves):
            v = u + offs[m]
            if not ok[v]:
                continue
            if not open_ring:
                if rule[m] == _ANY and not (ok[u + side1[m]] or ok[u + side2[m]]):
                    continue
                if rule[m] == _BOTH and not (ok[u + side1[m]] and ok[u + side2[m]]):
                    continue
            nd = d + lens[m] * 0.5 * (wu + weight[v])
            if nd < dist[v]:
                dist[v] = nd
                size = _heap_push(heap, size, _key(nd, v))
    return size


@njit(cache=True)
def _dijkstra(ok, weight, sources, offs, lens, side1, side2, rule, stop, slack):
    """Dijkstra on a flat padded grid.  ``ok`` uint8 open cells, ``weight`` per
    cell cost factor (an edge costs its length times the mean factor of its two
    cells), ``sources`` flat indices seeded at 0.  Returns float64 distances in
    cells, inf where unreached; with ``stop`` >= 0 also inf beyond ``slack``
    past the distance of cell ``stop`` (every cell up to there is exact)."""
    dist = np.full(ok.shape[0], np.inf)
    heap = np.empty(4096 + sources.shape[0] + offs.shape[0], np.int64)
    limit = np.full(1, np.inf)
    size = 0
    for s in sources:
        if dist[s] > 0.0:
            dist[s] = 0.0
            size = _heap_push(heap, size, _key(0.0, s))
    while size > 0:
        size = _settle(heap, size, dist, ok, weight, offs, lens, side1, side2, rule, stop, slack, limit)
        if size > 0:
            heap = np.concatenate((heap, np.empty_like(heap)))
    if size < 0:  # stopped at the horizon: the cells beyond hold upper bounds only
        dist[dist > limit[0]] = np.inf
    return dist


def _open_ring(ok: np.ndarray) -> np.ndarray:
    """[H, W] of the padded grid's interior: the cell and its 8 neighbours open.
    Every side cell of every move is such a neighbour, so Dijkstra skips the
    side rules there (10-20% faster on open floors)."""
    H, W = ok.shape[0] - 2 * _PAD, ok.shape[1] - 2 * _PAD
    ring = np.ones((H, W), bool)
    for dr in range(-1, 2):
        for dc in range(-1, 2):
            ring &= ok[_PAD + dr:_PAD + dr + H, _PAD + dc:_PAD + dc + W] > 0
    return ring


def distance_field(trav: np.ndarray, sources_rc: np.ndarray, cell_m: float,
                   clearance_m: np.ndarray | None = None, margin_m: float = 0.0,
                   penalty: float = 0.0, connectivity: int = 8, horizon_rc: tuple[int, int] | None = None,
                   horizon_slack_m: float = 0.0) -> np.ndarray:
    """float32 [H, W] geodesic distance (m) from the nearest source cell.

    With ``horizon_rc`` (row, col) the search stops once it is ``horizon_slack_m``
    past that cell's distance: the field is exact up to there and inf beyond (a
    planner that reads the field only downhill of the robot needs no more).

    ``sources_rc`` int [M, 2] (row, col).  A source is seeded even if it is not
    traversable (a target on furniture is reached by getting next to it), so it
    is the one non-traversable cell that may hold a finite value.

    An edge costs its length (1, sqrt 2 or sqrt 5 cells) times the mean over
    its two cells of ``1 + penalty * max(0, margin_m - clearance) / margin_m``,
    with ``clearance_m`` float32 [H, W] the distance to the nearest
    non-traversable cell (``Scene.clearance_m()``): paths keep ``margin_m`` off
    obstacles where the passage allows and still use narrow doors.  With
    ``penalty=0`` the field is the exact grid geodesic, whose worst-case error
    against Euclidean distance is ~8% for 8-connectivity and ~2.7% for 16.
    """
    trav = np.asarray(trav, dtype=bool)
    H, W = trav.shape
    src = np.asarray(sources_rc, dtype=np.int64).reshape(-1, 2)
    if ((src < 0) | (src >= (H, W))).any():
        raise ValueError(f"source cells {src.tolist()} outside the {H}x{W} grid")
    Wp = W + 2 * _PAD
    ok = np.zeros((H + 2 * _PAD, Wp), np.uint8)
    ok[_PAD:-_PAD, _PAD:-_PAD] = trav
    ok[_PAD:-_PAD, _PAD:-_PAD][_open_ring(ok)] = _OPEN_RING
    weight = np.ones(ok.shape, np.float64)
    if penalty > 0.0 and margin_m > 0.0 and clearance_m is not None:
        shortfall = np.maximum(0.0, margin_m - np.asarray(clearance_m, np.float64)) / margin_m
        weight[_PAD:-_PAD, _PAD:-_PAD] = 1.0 + penalty * shortfall
    moves = _moves(connectivity)
    offs = np.array([dr * Wp + dc for dr, dc, *_ in moves], np.int64)
    lens = np.array([m[2] for m in moves], np.float64)
    side1 = np.array([m[3][0] * Wp + m[3][1] for m in moves], np.int64)
    side2 = np.array([m[4][0] * Wp + m[4][1] for m in moves], np.int64)
    rule = np.array([m[5] for m in moves], np.int64)
    flat_src = (src[:, 0] + _PAD) * Wp + src[:, 1] + _PAD
    stop = -1 if horizon_rc is None else (int(horizon_rc[0]) + _PAD) * Wp + int(horizon_rc[1]) + _PAD
    dist = _dijkstra(ok.ravel(), weight.ravel(), flat_src, offs, lens, side1, side2, rule, np.int64(stop),
                     float(horizon_slack_m) / cell_m)
    dist = dist.reshape(ok.shape)[_PAD:-_PAD, _PAD:-_PAD] * cell_m
    return dist.astype(np.float32)


def fields_for_targets(trav: np.ndarray, targets_rc: Sequence[np.ndarray], cell_m: float,
                       clearance_m: np.ndarray | None = None, margin_m: float = 0.0,
                       penalty: float = 0.0, connectivity: int = 8,
                       out: np.ndarray | None = None) -> np.ndarray:
    """One :func:`distance_field` per target: float32 [K, H, W].

    ``targets_rc``: per target its source cells, [2] or [M, 2] (a target may be
    a set of cells).  With ``out`` (e.g. one env's slot ``fields[n]`` of shape
    [>=K, Hmax, Wmax]) the fields are written there, everything outside the
    grid's extent and any unused target slot set to inf, and ``out`` is returned.
    """
    H, W = trav.shape
    fields = [distance_field(trav, t, cell_m, clearance_m, margin_m, penalty, connectivity)
              for t in targets_rc]
    if out is None:
        return np.stack(fields) if fields else np.empty((0, H, W), np.float32)
    out[...] = np.inf
    for k, f in enumerate(fields):
        out[k, :H, :W] = f
    return out


# -- batched per-step queries -------------------------------------------------

@njit(cache=True)
def _lookup_one(field, hn, wn, ox, oy, cell_m, x, y):
    """Distance from the point (x, y) through the field: the minimum over its
    cell and the 8 neighbours of field + straight distance to that cell centre
    (diagonals only past an open side, as in the field), so the value varies
    continuously inside a cell and is 0 only at the target cell centre."""
    r0 = int(math.floor((y - oy) / cell_m))
    c0 = int(math.floor((x - ox) / cell_m))
    best = math.inf
    for dr in range(-1, 2):
        for dc in range(-1, 2):
            r, c = r0 + dr, c0 + dc
            if not (0 <= r < hn and 0 <= c < wn):
                continue
            f = field[r, c]
            if not f < math.inf:
                continue
            if dr != 0 and dc != 0 and not (_finite(field, hn, wn, r0, c) or _finite(field, hn, wn, r, c0)):
                continue
            ex = x - (ox + (c + 0.5) * cell_m)
            ey = y - (oy + (r + 0.5) * cell_m)
            best = min(best, f + math.sqrt(ex * ex + ey * ey))
    return best


@njit(cache=True)
def _finite(field, hn, wn, r, c):
    """Field value finite, the query-time stand-in for 'traversable and
    connected' (a side cell next to a finite cell is finite iff traversable)."""
    return 0 <= r < hn and 0 <= c < wn and field[r, c] < math.inf


@batched_kernel
def lookup(fields, h, w_, origin, cell_m, pose):
    """float32 [N, K] geodesic distance (m) from each robot to each target of
    ``fields`` [N, K, Hmax, Wmax] (see :func:`_lookup_one` for the continuous
    in-cell offset; exact to within a fraction of a cell), inf if unreachable."""
    n_env, n_tgt = fields.shape[0], fields.shape[1]
    out = np.empty((n_env, n_tgt), np.float32)
    for i in prange(n_env * n_tgt):
        n = i // n_tgt
        k = i - n * n_tgt
        out[n, k] = _lookup_one(fields[n, k], h[n], w_[n], origin[n, 0], origin[n, 1],
                                cell_m, pose[n, 0], pose[n, 1])
    return out


@njit(cache=True)
def descend(field, trav, n, hn, wn, r, c, cell_m, lookahead_m):
    """Follow steepest descent (largest drop per metre among 8 neighbours: on an
    unpenalised field that is exactly a shortest-path-tree parent) from cell
    (r, c) for ``lookahead_m`` of path or until the field is 0.  Returns the end
    cell and whether it is the target."""
    walked = 0.0  # in cells, so whole steps sum exactly; 1e-9 m absorbs rounding
    while field[r, c] > 0.0 and walked * cell_m < lookahead_m - 1e-9:
        f0 = field[r, c]
        best_slope, br, bc, blen = 0.0, -1, -1, 0.0
        for dr in range(-1, 2):
            for dc in range(-1, 2):
                rr, cc = r + dr, c + dc
                if (dr == 0 and dc == 0) or not (0 <= rr < hn and 0 <= cc < wn):
                    continue
                diag = dr != 0 and dc != 0
                if diag and not (_open(trav, n, hn, wn, r, cc) or _open(trav, n, hn, wn, rr, c)):
                    continue
                step = _SQRT2 if diag else 1.0
                slope = (f0 - field[rr, cc]) / step
                if slope > best_slope:
                    best_slope, br, bc, blen = slope, rr, cc, step
        if br < 0:
            break  # local minimum: only at a source
        r, c = br, bc
        walked += blen
    return r, c, field[r, c] == 0.0


@batched_kernel
def waypoint(fields, goal, trav, h, w_, origin, cell_m, pose, lookahead_m=0.5):
    """Waypoint along the (penalised) shortest path of each env's chosen target.

    ``fields`` [N, K, Hmax, Wmax] and ``goal`` [N]: env n follows
    ``fields[n, goal[n]]`` (indexed here, so no per-step copy).  From the
    robot's cell, descend the field until ``lookahead_m`` of path (Euclidean
    step lengths) is covered or the target is reached.  Returns ``wp_xy``
    [N, 2] float64 (that cell's centre) and ``reached_target`` [N] bool (the
    walk ended on the target, i.e. it is within ``lookahead_m``).  A robot whose
    cell is off the grid or unreachable gets its own position and False.
    """
    n_env = pose.shape[0]
    wp = np.empty((n_env, 2), np.float64)
    reached = np.zeros(n_env, np.bool_)
    for n in prange(n_env):
        ox, oy = origin[n, 0], origin[n, 1]
        r = int(math.floor((pose[n, 1] - oy) / cell_m))
        c = int(math.floor((pose[n, 0] - ox) / cell_m))
        field = fields[n, goal[n]]
        if not (0 <= r < h[n] and 0 <= c < w_[n]) or not field[r, c] < math.inf:
            wp[n, 0], wp[n, 1] = pose[n, 0], pose[n, 1]
            continue
        r, c, hit = descend(field, trav, n, h[n], w_[n], r, c, cell_m, lookahead_m)
        wp[n, 0] = ox + (c + 0.5) * cell_m
        wp[n, 1] = oy + (r + 0.5) * cell_m
        reached[n] = hit
    return wp, reached


@njit(cache=True)
def sight_carrot(field, trav, n, hn, wn, gx, gy, horizon, stride):
    """Walk the grid path (steepest descent of ``field``) from the robot at (gx, gy)
    (cell units) for up to ``horizon`` cells of path; returns the centre (x, y) of
    the farthest path cell such that every path cell before it is in straight-line
    reach of the robot.  Sight is checked every ``stride`` cells of path (each check
    walks the whole line, so checking every cell costs O(L^2)); the first 1.5 cells
    may be cut by the robot's own corner and are taken unchecked."""
    r, c = int(math.floor(gy)), int(math.floor(gx))
    best_x, best_y, walked, checked = c + 0.5, r + 0.5, 0.0, 0.0
    while field[r, c] > 0.0 and walked < horizon:
        nr, nc, _ = descend(field, trav, n, hn, wn, r, c, 1.0, 0.5)  # one grid step
        if nr == r and nc == c:
            break
        walked += math.sqrt(float((nr - r) ** 2 + (nc - c) ** 2))
        r, c = nr, nc
        if walked > 1.5:
            if walked - checked < stride:
                continue
            if not segment_free(trav, n, hn, wn, gx, gy, c + 0.5, r + 0.5):
                break
            checked = walked
        best_x, best_y = c + 0.5, r + 0.5
    return best_x, best_y


@batched_kernel
def sight_waypoint(fields, goal, goal_xy, trav, h, w_, origin, cell_m, pose, horizon_m):
    """Any-angle waypoint: the end of the first leg of the string-pulled
    (line-of-sight shortened) shortest path to ``goal_xy[n, goal[n]]``.

    That is the target itself when the straight line to it stays on traversable
    cells, else the farthest cell of the grid path (steepest descent of
    ``fields[n, goal[n]]``, up to ``horizon_m`` of path) such that every path
    cell up to it is in straight-line reach of the robot.  Unlike the grid walk
    of :func:`waypoint`, whose 45-degree steps among tied shortest paths depend on
    the world frame, its bearing rotates with the scene.  Returns xy [N, 2]; a
    robot off the field gets its own position."""
    n_env = pose.shape[0]
    wp = np.empty((n_env, 2), np.float64)
    for n in prange(n_env):
        ox, oy = origin[n, 0], origin[n, 1]
        gx, gy = (pose[n, 0] - ox) / cell_m, (pose[n, 1] - oy) / cell_m
        r, c = int(math.floor(gy)), int(math.floor(gx))
        field = fields[n, goal[n]]
        wp[n, 0], wp[n, 1] = pose[n, 0], pose[n, 1]
        if not (0 <= r < h[n] and 0 <= c < w_[n]) or not field[r, c] < math.inf:
            continue
        tx = (goal_xy[n, goal[n], 0] - ox) / cell_m
        ty = (goal_xy[n, goal[n], 1] - oy) / cell_m
        if segment_free(trav, n, h[n], w_[n], gx, gy, tx, ty):
            x, y = tx, ty  # the target is in straight-line reach: its exact bearing
        else:
            x, y = sight_carrot(field, trav, n, h[n], w_[n], gx, gy, horizon_m / cell_m, _SIGHT_STRIDE)
        wp[n, 0], wp[n, 1] = ox + x * cell_m, oy + y * cell_m
    return wp


def angle_bin(angle: np.ndarray, num_bins: int) -> np.ndarray:
    """int64: the direction bin of an egocentric angle (rad, 0 = ahead, counter-clockwise), bin 0
    centred straight ahead."""
    width = 2 * np.pi / num_bins
    return np.minimum(np.floor(np.mod(np.asarray(angle) + width / 2, 2 * np.pi) / width).astype(np.int64),
                      num_bins - 1)


def waypoint_bin(wp_xy: np.ndarray, pose: np.ndarray, num_bins: int = 12) -> tuple[np.ndarray, np.ndarray]:
    """Bearing of each waypoint in the robot frame: ``angle`` [N] rad in
    (-pi, pi], CCW positive (to the robot's left), and ``bin`` [N] int64 of
    ``num_bins`` equal sectors, bin 0 centred straight ahead, counting CCW
    (with 12: left = 3, behind = 6, right = 9)."""
    d = np.asarray(wp_xy, np.float64) - pose[:, :2]
    angle = np.arctan2(d[:, 1], d[:, 0]) - pose[:, 2]
    angle = np.pi - np.mod(np.pi - angle, 2 * np.pi)
    return angle, angle_bin(angle, num_bins)


# -- point-to-point and tours -------------------------------------------------

def path_length(trav: np.ndarray, a_xy, b_xy, cell_m: float, origin=(0.0, 0.0),
                connectivity: int = 8) -> float:
    """Geodesic length (m) from point a to point b: the field from b's cell,
    looked up at a with the in-cell offset (so it ends at b's cell centre),
    inf if b is off the grid or unreachable."""
    trav = np.asarray(trav, dtype=bool)
    H, W = trav.shape
    b_rc = (int(math.floor((b_xy[1] - origin[1]) / cell_m)), int(math.floor((b_xy[0] - origin[0]) / cell_m)))
    if not (0 <= b_rc[0] < H and 0 <= b_rc[1] < W):
        return math.inf
    field = distance_field(trav, np.array([b_rc]), cell_m, connectivity=connectivity)
    return float(_lookup_one(field, H, W, float(origin[0]), float(origin[1]), cell_m,
                             float(a_xy[0]), float(a_xy[1])))


def leg_distances(fields: np.ndarray, start_xy, targets_xy: np.ndarray, cell_m: float,
                  origin=(0.0, 0.0)) -> tuple[np.ndarray, np.ndarray]:
    """Inputs of the tour functions from one env's unpenalised fields [K, H, W]:
    ``d0`` [K] start -> target and ``D`` [K, K] target i -> target j."""
    K, H, W = fields.shape
    pts = np.vstack([np.asarray(start_xy, np.float64).reshape(1, 2),
                     np.asarray(targets_xy, np.float64).reshape(K, 2)])
    ox, oy = float(origin[0]), float(origin[1])
    legs = np.array([[_lookup_one(fields[k], H, W, ox, oy, cell_m, p[0], p[1]) for k in range(K)]
                     for p in pts]).reshape(K + 1, K)
    D = legs[1:].copy()
    np.fill_diagonal(D, 0.0)
    return legs[0], D


def shortest_tour(d0: np.ndarray, D: np.ndarray) -> tuple[float, tuple[int, ...]]:
    """Exact shortest open tour from the start through all K targets (brute
    force over the K! orders, vectorised; fine for K <= 8).  Returns (length,
    visiting order)."""
    d0, D = np.asarray(d0, np.float64), np.asarray(D, np.float64)
    K = d0.shape[0]
    if K == 0:
        return 0.0, ()
    orders = np.array(list(itertools.permutations(range(K))), np.int64)
    lengths = d0[orders[:, 0]] + D[orders[:, :-1], orders[:, 1:]].sum(axis=1)
    best = int(np.argmin(lengths))
    return float(lengths[best]), tuple(int(k) for k in orders[best])


def greedy_tour(d0: np.ndarray, D: np.ndarray) -> tuple[float, tuple[int, ...]]:
    """Nearest-first tour: each next target is the unvisited one nearest to the
    last visited (the start first); ties go to the lower index."""
    d0, D = np.asarray(d0, np.float64), np.asarray(D, np.float64)
    left = list(range(d0.shape[0]))
    order, length, dists = [], 0.0, d0
    while left:
        k = min(left, key=lambda j: dists[j])
        length += dists[k]
        order.append(k)
        left.remove(k)
        dists = D[k]
    return float(length), tuple(order)
