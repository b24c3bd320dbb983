"""A scene: a semantic grid plus the traversability grid of the robot centre.

Frame convention (one place, used everywhere): world ``x`` runs along grid
columns and world ``y`` along grid rows, ``cell (r, c)`` covers
``x in [ox + c*cell, ox + (c+1)*cell)`` and ``y in [oy + r*cell, oy + (r+1)*cell)``.
Yaw is counter-clockwise from +x.  The frame is right-handed with ``y`` up, so
pictures are drawn with rows flipped (``np.flipud``) to give a true top view.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from enum import IntEnum

import cv2
import numpy as np

from mosab.errors import SceneError


class SemanticClass(IntEnum):
    """Semantic class of a grid cell.  Targets are not cells: the task places them."""

    FREE = 0
    WALL = 1
    DOOR = 2  # an open doorway: traversable, does not block the camera
    SHELF = 3
    SOFA = 4
    TABLE = 5
    SINK = 6
    BED = 7
    CABINET = 8


#: Misc furniture categories, in class-id order.
FURNITURE = tuple(c for c in SemanticClass if c >= SemanticClass.SHELF)
NUM_CLASSES = len(SemanticClass)

#: Per class: does it stop a camera ray / the robot body?
BLOCKS_RAY = np.array([c not in (SemanticClass.FREE, SemanticClass.DOOR) for c in SemanticClass])
BLOCKS_ROBOT = BLOCKS_RAY.copy()


@dataclass
class Scene:
    """One floor plan on a regular grid.

    ``classes``: uint8 [H, W] semantic class per cell.
    ``traversable``: bool [H, W], cells where the robot *centre* may be (obstacles
    already dilated by the robot radius), restricted to one 4-connected region.
    """

    name: str
    classes: np.ndarray
    traversable: np.ndarray
    cell_m: float
    origin: tuple[float, float] = (0.0, 0.0)
    source: str = ""
    meta: dict = field(default_factory=dict)

    def __post_init__(self) -> None:
        if self.classes.shape != self.traversable.shape or self.classes.ndim != 2:
            raise SceneError(
                f"scene {self.name!r}: classes {self.classes.shape} and traversable "
                f"{self.traversable.shape} must be 2-D grids of the same shape")
        self.classes = np.ascontiguousarray(self.classes, dtype=np.uint8)
        self.traversable = np.ascontiguousarray(self.traversable, dtype=bool)
        if not self.traversable.any():
            raise SceneError(f"scene {self.name!r}: no traversable cell")

    # -- geometry -----------------------------------------------------------
    @property
    def shape(self) -> tuple[int, int]:
        return self.classes.shape  # type: ignore[return-value]

    @property
    def free_area_m2(self) -> float:
        """Traversable area of the robot centre, m²."""
        return float(self.traversable.sum()) * self.cell_m**2

    def world_to_cell(self, xy: np.ndarray) -> np.ndarray:
        """[..., 2] world (x, y) -> [..., 2] int (row, col) (may be out of bounds)."""
        xy = np.asarray(xy, dtype=np.float64)
        col = np.floor((xy[..., 0] - self.origin[0]) / self.cell_m)
        row = np.floor((xy[..., 1] - self.origin[1]) / self.cell_m)
        return np.stack([row, col], axis=-1).astype(np.int64)

    def cell_to_world(self, rc: np.ndarray) -> np.ndarray:
        """[..., 2] (row, col) -> [..., 2] world (x, y) of the cell centre."""
        rc = np.asarray(rc, dtype=np.float64)
        x = self.origin[0] + (rc[..., 1] + 0.5) * self.cell_m
        y = self.origin[1] + (rc[..., 0] + 0.5) * self.cell_m
        return np.stack([x, y], axis=-1)

    def clearance_m(self) -> np.ndarray:
        """float32 [H, W]: distance (m) from each traversable cell to the nearest
        non-traversable one (0 outside), cached."""
        if "_clearance" not in self.__dict__:
            dist = cv2.distanceTransform(self.traversable.astype(np.uint8), cv2.DIST_L2, 5)
            self.__dict__["_clearance"] = (dist * self.cell_m).astype(np.float32)
        return self.__dict__["_clearance"]


def disk(radius_cells: float) -> np.ndarray:
    """uint8 disk structuring element of the given radius in cells."""
    r = max(int(np.ceil(radius_cells - 1e-9)), 0)
    yy, xx = np.mgrid[-r:r + 1, -r:r + 1]
    return (xx**2 + yy**2 <= radius_cells**2 + 1e-9).astype(np.uint8)


def largest_component(mask: np.ndarray) -> np.ndarray:
    """The largest 4-connected component of a boolean mask.

    4-connected because motion and geodesics only cut a corner past an open side
    cell: two cells that touch only at a corner are not mutually reachable."""
    n, labels, stats, _ = cv2.connectedComponentsWithStats(mask.astype(np.uint8), connectivity=4)
    if n <= 1:
        return np.zeros_like(mask, dtype=bool)
    biggest = 1 + int(np.argmax(stats[1:, cv2.CC_STAT_AREA]))
    return labels == biggest


def traversable_from_classes(classes: np.ndarray, cell_m: float, robot_radius_m: float) -> np.ndarray:
    """Cells where a disk robot of ``robot_radius_m`` fits: blocked cells dilated
    by the radius, then the largest 4-connected region."""
    blocked = BLOCKS_ROBOT[classes].astype(np.uint8)
    if robot_radius_m > 0:
        blocked = cv2.dilate(blocked, disk(robot_radius_m / cell_m))
    return largest_component(blocked == 0)


def crop_to_content(scene: Scene, margin_m: float = 0.5) -> Scene:
    """Crop the grids to the bounding box of the traversable region plus a margin
    (which holds the walls around it), so per-scene buffers stay small; the world
    origin moves with the crop.  Cells outside a grid count as walls."""
    rows, cols = np.nonzero(scene.traversable)
    m = int(np.ceil(margin_m / scene.cell_m))
    r0, r1 = max(rows.min() - m, 0), min(rows.max() + m + 1, scene.shape[0])
    c0, c1 = max(cols.min() - m, 0), min(cols.max() + m + 1, scene.shape[1])
    origin = (scene.origin[0] + c0 * scene.cell_m, scene.origin[1] + r0 * scene.cell_m)
    return Scene(scene.name, scene.classes[r0:r1, c0:c1], scene.traversable[r0:r1, c0:c1],
                 scene.cell_m, origin, scene.source, dict(scene.meta))
