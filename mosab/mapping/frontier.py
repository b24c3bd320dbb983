"""How close the map's frontier comes in each direction, read off a heading-up crop.

A frontier pixel is an unexplored pixel next to (4-neighbourhood) one the robot
could stand on: free space, its own trace or a doorway. Per direction bin (bin 0
straight ahead, counter-clockwise, as the direction input) the feature is
``exp(-d / scale_m)`` of the closest frontier pixel in that bin, 0 where the crop
shows none. It is what a frontier explorer (SGoLAM) plans towards, made explicit
for a policy that otherwise has to learn it from pixels (``model.frontier_hint``).
Only the crop is read, so it needs nothing the agent has not mapped.
"""
from __future__ import annotations

from functools import lru_cache

import numpy as np

from mosab.mapping.palette import Palette
from mosab.sim.geodesic import angle_bin

#: pixels closer than this to the robot are left out: the robot disc and the prediction
#: marks are drawn there (crops.MARK_RADIUS_M = 0.5 m, plus a pixel), and a frontier that close says no direction
INNER_RADIUS_M = 0.8
#: the closeness exp(-d / SCALE_M): 0.72 at 1 m, 0.1 at the coarse crop's edge (7.4 m)
SCALE_M = 3.0


@lru_cache(maxsize=16)
def _geometry(size: int, extent_m: float, num_bins: int, scale_m: float):
    """Pixel order sorted by bin, the start of each bin's run, and each sorted pixel's
    closeness (0 inside :data:`INNER_RADIUS_M`)."""
    pixel_m = extent_m / size
    centre = (0.5 * size - np.arange(size) - 0.5) * pixel_m  # ahead of / left of the robot
    ahead, left = np.meshgrid(centre, centre, indexing="ij")  # row i: ahead, column j: left
    dist = np.hypot(ahead, left).ravel()
    bins = angle_bin(np.arctan2(left, ahead).ravel(), num_bins)
    order = np.argsort(bins, kind="stable")
    starts = np.searchsorted(bins[order], np.arange(num_bins))
    if len(np.unique(bins)) < num_bins:
        raise ValueError(f"a {size}-px crop is too small for {num_bins} frontier bins")
    close = np.where(dist >= INNER_RADIUS_M, np.exp(-dist / scale_m), 0.0).astype(np.float32)[order]
    for a in (order, starts, close):
        a.setflags(write=False)
    return order, starts, close


def frontier_closeness(crops: np.ndarray, palette: Palette, extent_m: float, num_bins: int,
                       scale_m: float = SCALE_M) -> np.ndarray:
    """float32 [N, B] from uint8 [N, 3, S, S] heading-up crops covering ``extent_m``."""
    n, _, size, _ = crops.shape
    order, starts, close = _geometry(size, float(extent_m), int(num_bins), float(scale_m))

    def is_(rgb) -> np.ndarray:
        c = np.asarray(rgb, np.uint8)
        return (crops[:, 0] == c[0]) & (crops[:, 1] == c[1]) & (crops[:, 2] == c[2])

    unexplored = is_(palette.unexplored)
    standable = is_(palette.free) | is_(palette.trace) | is_(palette.door)
    beside = np.zeros_like(standable)
    beside[:, 1:] |= standable[:, :-1]
    beside[:, :-1] |= standable[:, 1:]
    beside[:, :, 1:] |= standable[:, :, :-1]
    beside[:, :, :-1] |= standable[:, :, 1:]
    frontier = (unexplored & beside).reshape(n, -1)[:, order]
    return np.maximum.reduceat(np.where(frontier, close, np.float32(0)), starts, axis=1)
