"""How close a still-wanted target the map shows comes in each direction, along free
space, read off a heading-up crop (the target slot, ``model.target_hint``).

Per direction bin (bin 0 straight ahead, counter-clockwise, as the direction
input) the feature is ``exp(-d / scale_m)``, d the length of the shortest
8-connected path over pixels the robot could stand on (free space, its own trace,
doorways; a diagonal step counts sqrt 2) to a pixel 4-adjacent to one of a wanted
target's colour, binned by the direction in which that path leaves the robot's
disc (radius :data:`INNER_RADIUS_M`); 0 where the crop shows none. The map colours
only still-wanted targets so, and the task's found rule needs the robot near the
target, so this is the way to a target the map already shows: what a frontier
explorer (SGoLAM) plans along once it has seen one. A target behind a wall lights
the bin of the doorway, not the wall's. Only the crop is read, so it needs nothing
the agent has not mapped.
"""
from __future__ import annotations

import heapq
from functools import lru_cache

import numpy as np
from numba import njit

from mosab.mapping.palette import Palette
from mosab.sim.geodesic import angle_bin

#: pixels closer than this to the robot are left out: the robot disc and the prediction
#: marks are drawn there (crops.MARK_RADIUS_M = 0.5 m, plus a pixel), and a target that close says no direction
INNER_RADIUS_M = 0.8
#: the closeness exp(-d / SCALE_M): 0.72 at 1 m, 0.1 at the coarse crop's edge (7.4 m)
SCALE_M = 3.0


def _is(crops: np.ndarray, rgb) -> np.ndarray:
    """bool [N, S, S]: the pixels of uint8 crops [N, 3, S, S] in colour ``rgb``."""
    c = np.asarray(rgb, np.uint8)
    return (crops[:, 0] == c[0]) & (crops[:, 1] == c[1]) & (crops[:, 2] == c[2])


@lru_cache(maxsize=16)
def _disc_and_bins(size: int, extent_m: float, num_bins: int):
    """float64 [S, S]: each pixel's distance from the robot in pixels inside its disc, -1
    outside; int64 [S, S]: each pixel's bearing bin."""
    pixel_m = extent_m / size
    centre = (0.5 * size - np.arange(size) - 0.5) * pixel_m
    ahead, left = np.meshgrid(centre, centre, indexing="ij")
    dist = np.hypot(ahead, left)
    inside = dist < INNER_RADIUS_M
    if not inside.any():
        raise ValueError(f"a {size}-px crop of {extent_m} m has no pixel within {INNER_RADIUS_M} m of the robot")
    start = np.where(inside, dist / pixel_m, -1.0)
    bins = angle_bin(np.arctan2(left, ahead), num_bins).astype(np.int64)
    for a in (start, bins):
        a.setflags(write=False)
    return start, bins


def target_path_closeness(crops: np.ndarray, palette: Palette, extent_m: float, num_bins: int,
                          scale_m: float = SCALE_M) -> np.ndarray:
    """float32 [N, B] from uint8 [N, 3, S, S] heading-up crops covering ``extent_m`` (see the
    module doc). The robot's disc is passable whatever is drawn there (the robot and the
    prediction marks), and a target pixel inside it is left out."""
    n, _, size, _ = crops.shape
    standable = _is(crops, palette.free) | _is(crops, palette.trace) | _is(crops, palette.door)
    wanted = np.zeros_like(standable)
    for rgb in palette.targets:
        wanted |= _is(crops, rgb)
    start, bins = _disc_and_bins(size, float(extent_m), int(num_bins))
    inside = start >= 0
    length = np.full((n, num_bins), np.inf)
    _nearest_goal_paths(standable | inside, wanted & ~inside, start, bins, length)
    return np.exp(-length * (float(extent_m) / size) / float(scale_m)).astype(np.float32)  # 0 at inf


@njit(cache=True)  # serial: ~1-2 ms for 64 crops, less than a parallel launch saves
def _nearest_goal_paths(passable, goal, start, bins, length):
    """Dijkstra over ``passable`` pixels, 8-connected (a diagonal step costs sqrt 2), from
    the robot's disc (pixels with ``start`` >= 0: their distance from the robot, in pixels);
    every pixel out of the disc carries the bin of the pixel where its path left the disc.
    length[n, b] (pixels): to the nearest goal pixel (a target's), a 4-neighbour of a path reached
    via bin b; left as it is (inf) where none is."""
    n, size = passable.shape[0], passable.shape[1]
    for e in range(n):
        dist = np.full((size, size), np.inf)
        via = np.full((size, size), -1, np.int64)
        heap = [(0.0, 0)]  # an entry to type the list for numba, then taken out
        heap.pop()
        for i in range(size):
            for j in range(size):
                if start[i, j] >= 0:
                    dist[i, j] = start[i, j]
                    heap.append((start[i, j], i * size + j))
        heapq.heapify(heap)
        while heap:
            d, p = heapq.heappop(heap)
            i, j = p // size, p % size
            if d > dist[i, j]:
                continue  # a stale entry
            for di in range(-1, 2):
                for dj in range(-1, 2):
                    a, b = i + di, j + dj
                    if (di == 0 and dj == 0) or a < 0 or b < 0 or a >= size or b >= size:
                        continue
                    leave = via[i, j] if via[i, j] >= 0 else bins[a, b]
                    if di * dj == 0 and goal[e, a, b]:
                        length[e, leave] = min(length[e, leave], d + 1.0)
                    step = d + (1.0 if di * dj == 0 else 1.4142135623730951)
                    if passable[e, a, b] and step < dist[a, b]:
                        dist[a, b] = step
                        via[a, b] = leave
                        heapq.heappush(heap, (step, a * size + b))

