"""Egocentric crops of the global maps: the network's two map inputs.

A crop is a square window of ``extent_m`` centred on the robot, heading up, as
a **true top view**: the robot's left (world direction ``(-sin yaw, cos yaw)``)
is the crop's left.  (The paper's code rotates the unflipped map, which
mirrors the view; the paper describes a top view.)  Output pixel ``(i, j)``
centre is ``u = (j + 0.5 - S/2) * px`` metres to the robot's right and
``v = (S/2 - i - 0.5) * px`` ahead.

Each pixel covers a square of ``px = extent_m / size_px`` and takes the
highest-priority code (:data:`~mosab.mapping.palette.priority`) among a k x k
grid of points in it, so a one-cell wall line or a target disc survives
downsampling.  The points read the coarsest map level whose blocks are no
larger than a pixel (``SemanticMap.levels``: blocks of 2**l cells, each the
highest-priority code of its cells), with ``k = ceil(px / block)`` so points
are at most one block apart: at the paper's 2 cells per pixel that is one read
per pixel of the 2x2 level; nearest neighbour on the cells when a pixel is no
larger than a cell.  Cells outside the env's extent are unexplored.  Then two
marks are drawn:

* the robot, a filled disc of the robot's radius (at least 1 px) in
  ``palette.robot`` at the centre; no heading tick, since the heading is always up;
* the previous step's prediction: mark k at the centre of bin k, on a 0.5 m
  circle at ``k * 360/B`` degrees counter-clockwise from straight ahead (bin 0
  up, bin B/4 to the left), a square of ``round(0.1 m / px)`` pixels a side
  (at least 1) coloured ``round(palette.prediction * p_k)``: intensity
  proportional to the predicted probability (not normalised by the maximum),
  so the overlay carries the actual distribution.  Marks with ``p_k <= 0`` are
  not drawn (a zero prediction leaves the map untouched).

An extent that is not a whole number of cells per pixel costs more: 14.8 m
over 224 px is 2.002 cells, which needs 2 x 2 points on the 2x2 level (about
3.5 times the time of :data:`COARSE`).
"""
from __future__ import annotations

import math
from functools import lru_cache

import numpy as np
from numba import njit, prange

from mosab.sim.batched import batched_kernel
from mosab.mapping.palette import priority
from mosab.mapping.semantic_map import NUM_LEVELS, SemanticMap
from mosab.sim.world import World

#: Prediction marks: circle radius and square side (m).
MARK_RADIUS_M = 0.5
MARK_SIDE_M = 0.1
#: Paper crops (size_px, extent_m): 224 px at 6.6 cm and 84 px at 3.3 cm, i.e.
#: exactly 2 and 1 world cells per pixel (the paper rounds to 14.8 m and 2.77 m).
COARSE = (224, 224 * 0.066)
FINE = (84, 84 * 0.033)


def sampling(pixel_m: float, cell_m: float) -> tuple[int, int]:
    """(map level, k): the coarsest level whose blocks fit in a pixel and the k x k
    points per pixel that keep points <= 1 block apart.  A 1e-6 relative slack
    keeps a pixel of exactly 2 cells, up to rounding, on level 1 with k = 1."""
    ratio = pixel_m / cell_m
    level = min(max(int(math.floor(math.log2(ratio * (1 + 1e-6)))), 0), NUM_LEVELS - 1)
    return level, max(1, math.ceil(ratio / 2**level * (1 - 1e-6)))


@lru_cache(maxsize=16)
def _marks(num_bins: int, size: int, pixel_m: float) -> np.ndarray:
    """int64 [B, 4] pixel box (row0, row1, col0, col1) of each prediction mark:
    ``round(side / pixel)`` pixels (at least 1) a side, centred on the bin centre."""
    ang = 2 * np.pi * np.arange(num_bins) / num_bins
    radius, side = MARK_RADIUS_M / pixel_m, max(round(MARK_SIDE_M / pixel_m), 1)
    rows = np.round(0.5 * size - radius * np.cos(ang) - 0.5 * side)  # ahead = up
    cols = np.round(0.5 * size - radius * np.sin(ang) - 0.5 * side)  # counter-clockwise = to the left
    box = np.stack([rows, rows + side, cols, cols + side], -1)
    return _frozen(np.clip(box, 0, size).astype(np.int64))


@lru_cache(maxsize=16)
def _robot_disc(size: int, radius_px: float) -> np.ndarray:
    """int64 [S, 2] column span [lo, hi) of the robot disc (pixel centres within
    ``radius_px`` of the crop centre) in each row; lo = hi = 0 where it is empty."""
    dy = np.arange(size) + 0.5 - 0.5 * size
    dx = np.sqrt(np.maximum(radius_px**2 - dy**2, 0.0))
    lo = np.ceil(0.5 * size - dx - 0.5 - 1e-9)
    hi = np.floor(0.5 * size + dx - 0.5 + 1e-9) + 1
    inside = dy**2 <= radius_px**2
    return _frozen(np.stack([np.where(inside, lo, 0), np.where(inside, hi, 0)], -1).clip(0, size).astype(np.int64))


def _frozen(a: np.ndarray) -> np.ndarray:
    """Read-only, as the cached geometry is shared between calls."""
    a.setflags(write=False)
    return a


@njit(cache=True)
def _clip(x0, dx, hi, margin, j0, j1):
    """Narrow [j0, j1) to the j with -margin <= x0 + j*dx < hi + margin (conservatively)."""
    if dx == 0.0:
        return (j0, j1) if -margin <= x0 < hi + margin else (j0, j0)
    a, b = (-margin - x0) / dx, (hi + margin - x0) / dx
    if dx < 0.0:
        a, b = b, a
    return max(j0, int(math.floor(max(a, j0 - 1.0)))), min(j1, int(math.ceil(min(b, j1 + 1.0))) + 1)


@batched_kernel
def _crops(codes, h, w_, origin, cell_m, pose, cos_yaw, sin_yaw, size, pixel_m, k, prio, lut,
           robot_span, robot_rgb, pred, pred_rgb, marks, out):
    """out[n, :, i, :] for every env n and output row i (see the module doc).
    ``codes`` is one map level with blocks of ``cell_m`` and extents h, w_."""
    for t in prange(codes.shape[0] * size):
        n = t // size
        i = t - n * size
        hn, wn, m = h[n], w_[n], codes[n]
        c, s = cos_yaw[n], sin_yaw[n]
        # Sample point (a, b) of pixel (i, j), in steps of pixel_m / k: v = half - i*k - a - 0.5
        # ahead and u = j*k + b + 0.5 - half to the right; in grid units it is
        # (pose + v*fwd + u*right - origin) / cell_m with fwd = (c, s), right = (s, -c).
        step = pixel_m / (k * cell_m)
        half = 0.5 * size * k
        v0, u0 = half - i * k - 0.5, 0.5 - half
        x_row = (pose[n, 0] - origin[n, 0]) / cell_m + step * (v0 * c + u0 * s)
        y_row = (pose[n, 1] - origin[n, 1]) / cell_m + step * (v0 * s - u0 * c)
        ax, ay = -step * c, -step * s  # one sample row down (a + 1)
        bx, by = step * s, -step * c  # one sample column right (b + 1)
        # the row starts unexplored; only pixels whose samples can fall inside the extent are sampled
        j0, j1 = _clip(x_row, k * bx, wn, k * step * 1.5, 0, size)
        j0, j1 = _clip(y_row, k * by, hn, k * step * 1.5, j0, j1)
        p0, p1, p2 = out[n, 0, i], out[n, 1, i], out[n, 2, i]  # the R, G, B planes of this row
        p0[:] = lut[0, 0]
        p1[:] = lut[0, 1]
        p2[:] = lut[0, 2]
        if k == 1:  # nearest neighbour, the common case, free of the k x k loops
            for j in range(j0, j1):
                x, y = x_row + j * bx, y_row + j * by
                if x >= 0.0 and y >= 0.0:  # then int() is floor
                    r, col = int(y), int(x)
                    if r < hn and col < wn:
                        code = m[r, col]
                        p0[j] = lut[code, 0]
                        p1[j] = lut[code, 1]
                        p2[j] = lut[code, 2]
        else:
            for j in range(j0, j1):
                best = 0
                for a in range(k):
                    xa = x_row + j * k * bx + a * ax
                    ya = y_row + j * k * by + a * ay
                    for b in range(k):
                        x, y = xa + b * bx, ya + b * by
                        if x >= 0.0 and y >= 0.0:
                            r, col = int(y), int(x)
                            if r < hn and col < wn and prio[m[r, col]] > prio[best]:
                                best = m[r, col]
                p0[j] = lut[best, 0]
                p1[j] = lut[best, 1]
                p2[j] = lut[best, 2]
        for q in range(pred.shape[1]):
            if pred[n, q] > 0.0 and marks[q, 0] <= i < marks[q, 1]:
                for ch in range(3):
                    val = np.uint8(round(pred_rgb[ch] * min(pred[n, q], 1.0)))
                    for j in range(marks[q, 2], marks[q, 3]):
                        out[n, ch, i, j] = val
        for ch in range(3):
            for j in range(robot_span[i, 0], robot_span[i, 1]):
                out[n, ch, i, j] = robot_rgb[ch]


def egocentric_crops(sem_map: SemanticMap, world: World, size_px: int, extent_m: float,
                     prediction: np.ndarray | None = None, out: np.ndarray | None = None) -> np.ndarray:
    """uint8 [N, 3, size_px, size_px] (CHW) heading-up crops of every env's map
    covering ``extent_m`` square, with the robot and, if ``prediction`` (float
    [N, B] probabilities, e.g. the previous step's softmax) is given, its
    overlay.  Writes into ``out`` when given (same shape, uint8, C-contiguous)."""
    sem_map.sync(world)
    n = world.num_envs
    shape = (n, 3, size_px, size_px)
    if out is None:
        out = np.empty(shape, np.uint8)
    elif out.shape != shape or out.dtype != np.uint8 or not out.flags.c_contiguous:
        raise ValueError(f"out must be a C-contiguous uint8 array of shape {shape}")
    pred = np.zeros((n, 0), np.float32) if prediction is None else np.ascontiguousarray(prediction, np.float32)
    if pred.ndim != 2 or pred.shape[0] != n:
        raise ValueError(f"prediction must be [N={n}, bins], got {pred.shape}")
    pixel_m = extent_m / size_px
    level, k = sampling(pixel_m, sem_map.cell_m)
    block = 2**level
    pal = sem_map.palette
    yaw = world.pose[:, 2]
    _crops(sem_map.levels[level], -(-world.h // block), -(-world.w // block), world.origin, sem_map.cell_m * block,
           world.pose, np.cos(yaw), np.sin(yaw), size_px, pixel_m, k, priority, sem_map.lut,
           _robot_disc(size_px, max(world.config.robot.radius_m / pixel_m, 1.0)), np.array(pal.robot, np.uint8),
           pred, np.array(pal.prediction, np.float64), _marks(pred.shape[1], size_px, pixel_m), out)
    return out
