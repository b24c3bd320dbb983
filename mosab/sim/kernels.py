"""Batched numba kernels of the world: differential-drive motion and a 2D
semantic depth camera.

Data layout.  N env slots keep their scene grids in fixed buffers
``[N, Hmax, Wmax]``; ``h[n], w_[n]`` (int32) give each env's valid extent,
``origin[n]`` (float64 x, y) the world corner of its cell (0, 0), and one scalar
``cell_m`` is shared.  Cells outside an env's extent count as walls.  Poses are
``[N, 3]`` float64 (x, y, yaw) in the frame of :mod:`mosab.sim.scene`: x along
columns, y along rows, yaw counter-clockwise from +x.

Every kernel loops over envs (or envs x rays) with ``prange``; no iteration
depends on another, so results do not depend on the thread count, nor on
whether :mod:`mosab.sim.batched` runs the kernel's serial copy (small batches).  ``fastmath``
stays off so runs are bit-for-bit reproducible.

Both the motion check and the camera walk the grid with an exact
Amanatides-Woo traversal.  One corner rule is shared with
:mod:`mosab.sim.geodesic`: where a line passes exactly through a cell corner,
it gets through only if at least one of the two side cells is open, so nothing
slips through the point contact between two diagonal blocking cells.
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from mosab.sim.batched import batched_kernel
from mosab.sim.scene import SemanticClass

#: Class reported for a ray that leaves the env's extent (cells outside are walls).
OUT_OF_EXTENT_CLASS = int(SemanticClass.WALL)
#: Two boundary crossings closer than this (in the walk's parameter) are one
#: crossing through a corner.
_TIE = 1e-10


def max_cells_per_ray(max_range: float, cell_m: float) -> int:
    """Upper bound on the cells one ray of ``max_range`` visits: the size ``S``
    of ``cast_rays``' ``out_cells``.  A segment of length L crosses at most
    L(|cos|+|sin|)/cell + 2 cell boundaries, and |cos|+|sin| <= sqrt(2)."""
    return int(math.ceil(math.sqrt(2.0) * max_range / cell_m)) + 3


def cells_of(pose: np.ndarray, origin: np.ndarray, cell_m: float) -> np.ndarray:
    """[N, 3] poses -> [N, 2] int64 (row, col) of each robot centre (may be out
    of the extent), with the same floor rule the kernels use."""
    col = np.floor((pose[:, 0] - origin[:, 0]) / cell_m)
    row = np.floor((pose[:, 1] - origin[:, 1]) / cell_m)
    return np.stack([row, col], axis=-1).astype(np.int64)


# -- shared grid helpers ------------------------------------------------------

@njit(cache=True)
def _open(grid, n, hn, wn, r, c):
    """grid[n, r, c] as a bool, False outside the env's extent."""
    return 0 <= r < hn and 0 <= c < wn and bool(grid[n, r, c])


@njit(cache=True)
def _dda_init(gx, gy, ux, uy):
    """Start an Amanatides-Woo walk at grid point (gx, gy) (cell units) moving
    by (ux, uy) cells per unit of the walk parameter t.  Returns the start cell
    (r, c), the steps (sr, sc), the t of the next row/column boundary (tmy, tmx)
    and the t between boundaries (tdy, tdx); inf along an axis with no motion."""
    r = int(math.floor(gy))
    c = int(math.floor(gx))
    sc, tmx, tdx = 0, math.inf, math.inf
    if ux > 0.0:
        sc, tmx, tdx = 1, (c + 1 - gx) / ux, 1.0 / ux
    elif ux < 0.0:
        sc, tmx, tdx = -1, (c - gx) / ux, -1.0 / ux
    sr, tmy, tdy = 0, math.inf, math.inf
    if uy > 0.0:
        sr, tmy, tdy = 1, (r + 1 - gy) / uy, 1.0 / uy
    elif uy < 0.0:
        sr, tmy, tdy = -1, (r - gy) / uy, -1.0 / uy
    return r, c, sr, sc, tmy, tmx, tdy, tdx


# -- motion -------------------------------------------------------------------

@njit(cache=True)
def segment_free(trav, n, hn, wn, gx0, gy0, gx1, gy1):
    """May the robot centre move straight from (gx0, gy0) to (gx1, gy1) (cell
    units)?  Every cell entered must be traversable (the start cell is not
    checked, the end cell always is), so a long step cannot jump a thin wall."""
    if not _open(trav, n, hn, wn, int(math.floor(gy1)), int(math.floor(gx1))):
        return False
    r, c, sr, sc, tmy, tmx, tdy, tdx = _dda_init(gx0, gy0, gx1 - gx0, gy1 - gy0)
    while True:
        if tmx < tmy - _TIE:
            if tmx > 1.0:
                return True
            c += sc
            tmx += tdx
        elif tmy < tmx - _TIE:
            if tmy > 1.0:
                return True
            r += sr
            tmy += tdy
        else:  # exactly through a corner
            if min(tmx, tmy) > 1.0:
                return True
            if not (_open(trav, n, hn, wn, r, c + sc) or _open(trav, n, hn, wn, r + sr, c)):
                return False
            r += sr
            c += sc
            tmx += tdx
            tmy += tdy
        if not _open(trav, n, hn, wn, r, c):
            return False


@njit(cache=True)
def _wrap(a):
    """Angle to (-pi, pi]."""
    return math.pi - ((math.pi - a) % (2.0 * math.pi))


@njit(cache=True)
def _unicycle_step(yaw, v, w, dt):
    """Displacement of the exact constant-(v, w) arc over dt: the chord
    v dt sinc(w dt / 2) along the mid-yaw.  (The radius form r (sin(yaw + w dt)
    - sin(yaw)) cancels catastrophically for tiny w: r ~ 1e7 m lost ~1e-9 m.)"""
    half = 0.5 * w * dt
    sinc = 1.0 - half * half / 6.0 if abs(half) < 1e-4 else math.sin(half) / half
    step = v * dt * sinc
    mid = yaw + half
    return step * math.cos(mid), step * math.sin(mid)


@njit(cache=True)
def _move_one(pose, n, v, w, dt, substeps, trav, hn, wn, ox, oy, cell_m):
    """Integrate env n in place; returns (collided, distance travelled)."""
    dts = dt / substeps
    collided = False
    dist = 0.0
    for _ in range(substeps):
        x, y, yaw = pose[n, 0], pose[n, 1], pose[n, 2]
        dx, dy = _unicycle_step(yaw, v, w, dts)
        if dx != 0.0 or dy != 0.0:
            gx, gy = (x - ox) / cell_m, (y - oy) / cell_m
            gdx, gdy = dx / cell_m, dy / cell_m
            if not segment_free(trav, n, hn, wn, gx, gy, gx + gdx, gy + gdy):
                collided = True
                if segment_free(trav, n, hn, wn, gx, gy, gx + gdx, gy):
                    dy = 0.0  # slide along a wall that blocks y
                elif segment_free(trav, n, hn, wn, gx, gy, gx, gy + gdy):
                    dx = 0.0  # slide along a wall that blocks x
                else:
                    dx = dy = 0.0
            pose[n, 0] = x + dx
            pose[n, 1] = y + dy
            dist += math.sqrt(dx * dx + dy * dy)
        pose[n, 2] = _wrap(yaw + w * dts)
    return collided, dist


@batched_kernel
def integrate_motion(pose, v, w, dt, substeps, trav, h, w_, origin, cell_m,
                     out_collided, out_dist):
    """Advance every robot by one control step of differential drive.

    ``pose`` [N, 3] float64 is updated in place; ``v`` [N] m/s and ``w`` [N]
    rad/s are held for ``dt`` s, integrated as ``substeps`` exact arcs.  A
    substep whose straight chord would enter a non-traversable cell (any cell on
    the way, not only the end cell) is replaced by its x part alone, else its y
    part alone (sliding along the wall), else no translation; yaw always
    integrates, so turning in place is always possible.  The chord stands in
    for the arc, which is off by at most v*dt_s*|w*dt_s|/8: far below a cell.

    Writes (overwrites) ``out_collided[n]`` = some substep was blocked (a slide
    counts) and ``out_dist[n]`` = translation actually travelled this call (m);
    the caller sums the latter for path length.
    """
    for n in prange(pose.shape[0]):
        out_collided[n], out_dist[n] = _move_one(
            pose, n, v[n], w[n], dt, substeps, trav, h[n], w_[n],
            origin[n, 0], origin[n, 1], cell_m)


# -- camera -------------------------------------------------------------------

@njit(cache=True)
def _ray_angle(yaw, fov_rad, num_rays, j):
    """Ray j of num_rays across the field of view; ray 0 is the leftmost (CCW-most)."""
    if num_rays == 1:
        return yaw
    return yaw + 0.5 * fov_rad - j * fov_rad / (num_rays - 1)


@njit(cache=True)
def _camera(pose, n, cam_offset_m):
    yaw = pose[n, 2]
    return pose[n, 0] + cam_offset_m * math.cos(yaw), pose[n, 1] + cam_offset_m * math.sin(yaw)


@njit(cache=True)
def _cast_one(classes, n, hn, wn, ox, oy, cell_m, blocks_ray, cx, cy, ang, max_range, cells):
    """Walk one ray from the camera (cx, cy).  Fills ``cells`` (flat r*Wmax+c
    from the camera on, up to and including the hit cell) and returns
    (depth, hit class or -1, number of cells).  An out-of-extent hit is a wall
    hit but lists no cell, having no index."""
    wmax = classes.shape[2]
    cap = cells.shape[0]
    dx, dy = math.cos(ang), math.sin(ang)
    r, c, sr, sc, tmy, tmx, tdy, tdx = _dda_init(
        (cx - ox) / cell_m, (cy - oy) / cell_m, dx / cell_m, dy / cell_m)
    count = 0
    t = 0.0
    while True:
        if not (0 <= r < hn and 0 <= c < wn):
            return t, OUT_OF_EXTENT_CLASS, count
        if count < cap:
            cells[count] = r * wmax + c
            count += 1
        cls = classes[n, r, c]
        if blocks_ray[cls]:
            return t, cls, count
        if tmx < tmy - _TIE:
            t = tmx
            c += sc
            tmx += tdx
        elif tmy < tmx - _TIE:
            t = tmy
            r += sr
            tmy += tdy
        else:  # exactly through a corner: blocked if both side cells block
            t = min(tmx, tmy)
            if t > max_range:
                return max_range, -1, count
            if _ray_blocked(classes, n, hn, wn, blocks_ray, r, c + sc) and \
                    _ray_blocked(classes, n, hn, wn, blocks_ray, r + sr, c):
                c += sc  # report the x-side cell as the hit
                tmx += tdx
            else:
                r += sr
                c += sc
                tmx += tdx
                tmy += tdy
        if t > max_range:
            return max_range, -1, count


@njit(cache=True)
def _ray_blocked(classes, n, hn, wn, blocks_ray, r, c):
    return not (0 <= r < hn and 0 <= c < wn) or blocks_ray[classes[n, r, c]]


@njit(cache=True)
def _disc_entry(px, py, dx, dy, radius):
    """Distance along the unit ray (dx, dy) from the origin at which it enters a
    disc centred at (px, py) relative to the origin: 0 if the origin is inside,
    inf if the ray misses it or it lies behind."""
    t0 = px * dx + py * dy
    perp2 = px * px + py * py - t0 * t0
    if perp2 > radius * radius:
        return math.inf
    half = math.sqrt(max(radius * radius - perp2, 0.0))
    if t0 + half < 0.0:
        return math.inf
    return max(t0 - half, 0.0)


@batched_kernel
def cast_rays(pose, classes, h, w_, origin, cell_m, blocks_ray, fov_rad, num_rays,
              max_range, cam_offset_m, obj_xy, obj_radius, obj_active,
              out_depth, out_hit_class, out_cells, out_count, out_obj_seen):
    """Semantic 2D depth scan of every robot, by exact grid traversal.

    Rays leave the camera (robot centre + ``cam_offset_m`` along the heading);
    ray j points at ``yaw + fov/2 - j*fov/(R-1)`` (ray 0 leftmost).  A ray stops
    in the first cell whose class blocks (``blocks_ray[class]``) or that lies
    outside the extent (reported as ``OUT_OF_EXTENT_CLASS``), or at
    ``max_range``.  Where it passes exactly through a corner it stops if both
    side cells block (the x-side one is reported), so it never slips through a
    diagonal gap.

    Outputs (overwritten): ``out_depth[n, j]`` f32 = distance from the camera to
    where the ray enters the hit cell, else ``max_range``; always >= 0 (0 when
    the camera is inside a blocking cell) and not clipped to any minimum range,
    which is the caller's business.  ``out_hit_class`` int16, -1 = no hit in
    range.  ``out_cells[n, j, :out_count[n, j]]`` int32 = flat ``r*Wmax + c`` of
    the cells the ray visits in order, consecutive ones 4- or 8-adjacent, the
    hit cell last (an out-of-extent hit is not listed).  Size the last axis with
    :func:`max_cells_per_ray`.  ``out_obj_seen[n, k]`` = some ray passes within
    ``obj_radius[n, k]`` of active target k no farther than its depth (targets
    are seen but never block rays).
    """
    n_env = pose.shape[0]
    if out_depth.shape[1] != num_rays:
        raise ValueError("out_depth.shape[1] must equal num_rays")
    for i in prange(n_env * num_rays):
        n = i // num_rays
        j = i - n * num_rays
        cx, cy = _camera(pose, n, cam_offset_m)
        depth, cls, count = _cast_one(
            classes, n, h[n], w_[n], origin[n, 0], origin[n, 1], cell_m, blocks_ray,
            cx, cy, _ray_angle(pose[n, 2], fov_rad, num_rays, j), max_range, out_cells[n, j])
        out_depth[n, j] = depth
        out_hit_class[n, j] = cls
        out_count[n, j] = count
    n_obj = obj_xy.shape[1]
    for i in prange(n_env * n_obj):
        n = i // n_obj
        k = i - n * n_obj
        seen = False
        if obj_active[n, k]:
            cx, cy = _camera(pose, n, cam_offset_m)
            px, py = obj_xy[n, k, 0] - cx, obj_xy[n, k, 1] - cy
            for j in range(num_rays):
                ang = _ray_angle(pose[n, 2], fov_rad, num_rays, j)
                if _disc_entry(px, py, math.cos(ang), math.sin(ang), obj_radius[n, k]) <= out_depth[n, j]:
                    seen = True
                    break
        out_obj_seen[n, k] = seen


@batched_kernel
def ray_objects(pose, fov_rad, num_rays, cam_offset_m, obj_xy, obj_radius, obj_active,
                depth, out_obj, out_obj_depth):
    """Per ray, the nearest active target disc it enters before its ``depth``
    (from :func:`cast_rays`): ``out_obj[n, j]`` int16 target index or -1 and
    ``out_obj_depth[n, j]`` f32 its entry distance (``depth`` where none), so a
    semantic image can paint targets over the scan."""
    n_env = pose.shape[0]
    for i in prange(n_env * num_rays):
        n = i // num_rays
        j = i - n * num_rays
        cx, cy = _camera(pose, n, cam_offset_m)
        ang = _ray_angle(pose[n, 2], fov_rad, num_rays, j)
        dx, dy = math.cos(ang), math.sin(ang)
        best, best_t = -1, depth[n, j]
        for k in range(obj_xy.shape[1]):
            if obj_active[n, k]:
                t = _disc_entry(obj_xy[n, k, 0] - cx, obj_xy[n, k, 1] - cy, dx, dy, obj_radius[n, k])
                if t <= best_t and (best < 0 or t < best_t):
                    best, best_t = k, t
        out_obj[n, j] = best
        out_obj_depth[n, j] = best_t
