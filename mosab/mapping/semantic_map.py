"""The global semantic map of every env, built from the camera scans.

The paper projects depth and semantic pixels into a top-down global map
annotated with the agent's trace; here the camera is already a 2D scan through
the world grid, so the map is a code grid (:class:`~mosab.mapping.palette.Code`)
in the world's own cells: the cells a ray crosses are free space (or an open
doorway), the cell it stops in is a wall or a piece of furniture, a disc around
the robot centre marks its trace, and a target's disc is painted once the
camera has seen it.

A cell's semantic class never changes, so a sensed cell is written once, while
it is still unexplored.  That one rule keeps the trace from being overwritten
by free space (the paper's code restores it after every frame) and walls from
being re-marked.  Targets are the exception: their discs are repainted every
step from ``wanted``, so a found target turns grey as soon as the task says so.

Coarse crops need the highest-priority code over blocks of cells, so the map
keeps two pooled levels next to the cells, updated with every write:
``levels[l]`` holds, per block of ``2**l x 2**l`` cells, the code of highest
:data:`~mosab.mapping.palette.priority` (a crop at 2 cells per pixel then reads
one value per pixel instead of four).

``levels[0]`` (= ``codes``, uint8 [N, Hmax, Wmax]) shares the world's layout
(flat cell index ``r * Wmax + c``, the one :class:`~mosab.sim.world.Scan`
lists) and grows with the world's buffers.  Rows are world ``y`` (up):
pictures flip them.
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from mosab.sim.batched import batched_kernel
from mosab.mapping.palette import NUM_TARGET_CATEGORIES, Code, Palette, code_of_class, priority
from mosab.sim.world import Scan, World

#: Map levels kept: cells, 2x2 and 4x4 blocks.
NUM_LEVELS = 3

# Codes and priorities reach the kernels as arguments, not globals: numba's cache
# is keyed by this file alone and would keep stale copies of palette.py's values.
_PAINT = np.array([Code.TRACE, Code.TARGET_0, Code.FOUND], np.int64)


@njit(cache=True)
def _pool_block(dst, src, prio, n, r, c):
    """dst[n, r, c] = the highest-priority code of src's 2x2 block under it."""
    best = 0
    for rr in range(2 * r, min(2 * r + 2, src.shape[1])):
        for cc in range(2 * c, min(2 * c + 2, src.shape[2])):
            code = src[n, rr, cc]
            if prio[code] > prio[best]:
                best = code
    dst[n, r, c] = best


@njit(cache=True)
def _put(l0, l1, l2, prio, n, r, c, code):
    """Write one cell and refresh the blocks above it."""
    if l0[n, r, c] != code:
        l0[n, r, c] = code
        _pool_block(l1, l0, prio, n, r >> 1, c >> 1)
        _pool_block(l2, l1, prio, n, r >> 2, c >> 2)


@batched_kernel
def _pool_level(dst, src, prio):
    """Recompute a whole level from the one below (after the buffers grew)."""
    for n in prange(dst.shape[0]):
        for r in range(dst.shape[1]):
            for c in range(dst.shape[2]):
                _pool_block(dst, src, prio, n, r, c)


@njit(cache=True)
def _paint_disc(l0, l1, l2, prio, n, hn, wn, ox, oy, cell_m, x, y, radius, code, keep_prio):
    """Set the cells whose centre lies within ``radius`` of (x, y), and always the
    cell holding (x, y), to ``code``, except cells of priority >= ``keep_prio``."""
    gx, gy = (x - ox) / cell_m, (y - oy) / cell_m
    rad = radius / cell_m
    r_in, c_in = int(math.floor(gy)), int(math.floor(gx))
    for r in range(max(int(math.floor(gy - rad)), 0), min(int(math.floor(gy + rad)) + 1, hn)):
        for c in range(max(int(math.floor(gx - rad)), 0), min(int(math.floor(gx + rad)) + 1, wn)):
            dx, dy = c + 0.5 - gx, r + 0.5 - gy
            if (dx * dx + dy * dy <= rad * rad or (r == r_in and c == c_in)) and prio[l0[n, r, c]] < keep_prio:
                _put(l0, l1, l2, prio, n, r, c, code)


@batched_kernel
def _integrate(l0, l1, l2, prio, paint, classes, h, w_, origin, cell_m, pose, cells, count, code_of_cls,
               trace_radius, goal_xy, goal_radius, goal_active, goal_seen, target_category, wanted, seen):
    """One step of every env: ray cells, the trace disc, then the seen targets
    (``seen`` accumulates).  ``paint`` = (TRACE, TARGET_0, FOUND) codes."""
    trace, target_0, found = paint[0], paint[1], paint[2]
    wmax = l0.shape[2]
    flat = l0.reshape(l0.shape[0], l0.shape[1] * wmax)
    for n in prange(l0.shape[0]):
        for j in range(cells.shape[1]):
            for i in range(count[n, j]):
                idx = cells[n, j, i]
                if flat[n, idx] == 0:  # unexplored: becomes free, door, or (the hit cell) wall/furniture
                    r = idx // wmax
                    c = idx - r * wmax
                    _put(l0, l1, l2, prio, n, r, c, code_of_cls[classes[n, r, c]])
        hn, wn, ox, oy = h[n], w_[n], origin[n, 0], origin[n, 1]
        _paint_disc(l0, l1, l2, prio, n, hn, wn, ox, oy, cell_m, pose[n, 0], pose[n, 1], trace_radius, trace,
                    int(prio[found]))  # not over targets
        for k in range(goal_xy.shape[1]):
            cat = target_category[n, k]
            if goal_active[n, k] and cat >= 0 and (seen[n, k] or goal_seen[n, k]):
                seen[n, k] = True
                _paint_disc(l0, l1, l2, prio, n, hn, wn, ox, oy, cell_m, goal_xy[n, k, 0], goal_xy[n, k, 1],
                            goal_radius[n, k], target_0 + cat if wanted[n, k] else found, 256)


class SemanticMap:
    """Global code maps of N envs, integrated from the world's scans.

    ``codes``: uint8 [N, Hmax, Wmax], :class:`Code` per cell (world layout);
    ``levels``: ``codes`` and its pooled 2x2 and 4x4 block levels.
    ``seen``: bool [N, G], goal k has been seen since the env's reset (its disc is
    in the map): the "seen" half of the task's found rule.
    """

    def __init__(self, world: World, trace_radius_m: float = 0.065, palette: Palette = Palette()):
        self.trace_radius_m = trace_radius_m  # 0.065 m: a band ~13 cm wide, the paper's 4 px
        self.palette = palette
        self.lut = palette.lut()
        self.cell_m = world.config.cell_m
        self.levels = self._allocate(world.num_envs, *world.classes.shape[1:])
        self.seen = np.zeros((world.num_envs, world.config.max_goals), np.bool_)

    @staticmethod
    def _allocate(n: int, hmax: int, wmax: int) -> list[np.ndarray]:
        return [np.zeros((n, -(-hmax // 2**lv), -(-wmax // 2**lv)), np.uint8) for lv in range(NUM_LEVELS)]

    @property
    def codes(self) -> np.ndarray:
        return self.levels[0]

    def sync(self, world: World) -> None:
        """Grow the buffers to the world's (they grow when a bigger scene arrives);
        each env's cells keep their (row, col)."""
        if self.codes.shape[1:] != world.classes.shape[1:]:
            old = self.codes
            self.levels = self._allocate(old.shape[0], *world.classes.shape[1:])
            self.codes[:, : old.shape[1], : old.shape[2]] = old
            for lv in range(1, NUM_LEVELS):
                _pool_level(self.levels[lv], self.levels[lv - 1], priority)

    def state_dict(self) -> dict:
        """The cell codes (uint8) and the seen flags; the pooled levels are recomputed on load."""
        return {"codes": self.codes.copy(), "seen": self.seen.copy()}

    def load_state_dict(self, st: dict) -> None:
        codes = np.asarray(st["codes"], np.uint8)
        self.levels = self._allocate(*codes.shape)
        self.codes[:] = codes
        for lv in range(1, NUM_LEVELS):
            _pool_level(self.levels[lv], self.levels[lv - 1], priority)
        self.seen[:] = st["seen"]

    def reset(self, env_ids) -> None:
        """Forget the given envs' maps (all unexplored, nothing seen)."""
        for level in self.levels:
            level[env_ids] = Code.UNEXPLORED
        self.seen[env_ids] = False

    def integrate(self, world: World, scan: Scan, target_category: np.ndarray, wanted: np.ndarray) -> None:
        """Add this step's scan, trace and seen targets to every env's map.

        ``target_category`` int [N, G]: the category (0..5) of goal slot k, -1 =
        no target there (never painted, never seen).  ``wanted`` bool [N, G]:
        still to find; a seen target is painted in its category's code while
        wanted and FOUND otherwise (also every category not asked for)."""
        self.sync(world)
        cat = np.ascontiguousarray(target_category, np.int64)
        if cat.size and cat.max() >= NUM_TARGET_CATEGORIES:
            raise ValueError(f"target categories must be < {NUM_TARGET_CATEGORIES}, got {cat.max()}")
        _integrate(*self.levels, priority, _PAINT, world.classes, world.h, world.w, world.origin, self.cell_m,
                   world.pose, scan.cells, scan.count, code_of_class, self.trace_radius_m, world.goal_xy,
                   world.goal_radius, world.goal_active, scan.goal_seen, cat, np.ascontiguousarray(wanted, np.bool_),
                   self.seen)

    def mark_found(self, world: World, env_ids, goal_idx) -> None:
        """Recolour found targets now (``integrate`` also does it from ``wanted``
        next step), so this step's crops already show them as found."""
        for n, k in zip(np.atleast_1d(env_ids), np.atleast_1d(goal_idx)):  # a few events per step
            if self.seen[n, k]:
                _paint_disc(*self.levels, priority, int(n), world.h[n], world.w[n], world.origin[n, 0],
                            world.origin[n, 1], self.cell_m, world.goal_xy[n, k, 0], world.goal_xy[n, k, 1],
                            world.goal_radius[n, k], int(Code.FOUND), 256)

    def rgb(self, world: World, env: int) -> np.ndarray:
        """uint8 [h, w, 3] RGB picture of env's map over its scene extent, rows as
        stored (row 0 = lowest y): ``np.flipud`` gives a true top view."""
        return self.lut[self.codes[env, : world.h[env], : world.w[env]]]

    def explored_m2(self, world: World, env: int) -> float:
        """Area of env's cells that are no longer unexplored, m²."""
        return float(np.count_nonzero(self.codes[env, : world.h[env], : world.w[env]])) * self.cell_m**2
