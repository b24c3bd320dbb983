"""Pictures of scenes and rollouts (OpenCV, BGR uint8), drawn as true top views.

Grids store world ``y`` along rows, so images flip the rows (y up).  ``scale``
pixels per cell keeps small scenes readable.
"""
from __future__ import annotations

import cv2
import numpy as np

from mosab.sim.scene import Scene, SemanticClass

#: BGR colour per semantic class for ground-truth scene pictures.
CLASS_BGR = {
    SemanticClass.FREE: (245, 245, 245),
    SemanticClass.WALL: (40, 90, 30),
    SemanticClass.DOOR: (60, 120, 200),
    SemanticClass.SHELF: (150, 80, 160),
    SemanticClass.SOFA: (80, 160, 230),
    SemanticClass.TABLE: (40, 170, 200),
    SemanticClass.SINK: (200, 170, 80),
    SemanticClass.BED: (180, 120, 240),
    SemanticClass.CABINET: (110, 110, 190),
}
MARGIN_BGR = (205, 205, 205)  # free cells the robot centre cannot reach (radius margin)
TRAJ_BGR = (30, 30, 220)
RAY_BGR = (0, 200, 255)
GOAL_BGR = (120, 120, 120)


def scene_image(scene: Scene, scale: int = 2) -> np.ndarray:
    """Semantic classes with the non-traversable free margin shaded."""
    lut = np.zeros((256, 3), np.uint8)
    for cls, bgr in CLASS_BGR.items():
        lut[int(cls)] = bgr
    img = lut[scene.classes]
    img[(scene.classes == SemanticClass.FREE) & ~scene.traversable] = MARGIN_BGR
    img = np.ascontiguousarray(img[::-1])
    return cv2.resize(img, None, fx=scale, fy=scale, interpolation=cv2.INTER_NEAREST) if scale != 1 else img


def to_pixels(scene: Scene, xy: np.ndarray, scale: int) -> np.ndarray:
    """[..., 2] world xy -> [..., 2] int image (x, y) pixel coordinates of a scene_image."""
    xy = np.asarray(xy, np.float64)
    col = (xy[..., 0] - scene.origin[0]) / scene.cell_m
    row = scene.shape[0] - (xy[..., 1] - scene.origin[1]) / scene.cell_m
    return np.round(np.stack([col, row], -1) * scale).astype(np.int32)


def draw_rollout(img: np.ndarray, scene: Scene, trajectory: np.ndarray | None = None,
                 rays: tuple[np.ndarray, np.ndarray] | None = None, goals: np.ndarray | None = None,
                 pose: np.ndarray | None = None, scale: int = 2) -> np.ndarray:
    """Overlay a trajectory [T, 2], camera rays (origin [2], ends [R, 2]), goals [G, 2]
    (numbered in order) and the robot pose (x, y, yaw) on a scene image (in place)."""
    if rays is not None:
        start = tuple(int(v) for v in to_pixels(scene, rays[0], scale))
        for end in to_pixels(scene, rays[1], scale):
            cv2.line(img, start, (int(end[0]), int(end[1])), RAY_BGR, 1, cv2.LINE_AA)
    if trajectory is not None and len(trajectory) > 1:
        cv2.polylines(img, [to_pixels(scene, trajectory, scale).reshape(-1, 1, 2)], False, TRAJ_BGR,
                      max(1, scale), cv2.LINE_AA)
    if goals is not None:
        for k, g in enumerate(to_pixels(scene, goals, scale)):
            centre = (int(g[0]), int(g[1]))
            cv2.circle(img, centre, 5 * scale, GOAL_BGR, -1, cv2.LINE_AA)
            cv2.putText(img, str(k + 1), (centre[0] - 3 * scale, centre[1] + 3 * scale),
                        cv2.FONT_HERSHEY_SIMPLEX, 0.3 * scale, (255, 255, 255), 1, cv2.LINE_AA)
    if pose is not None:
        p = to_pixels(scene, pose[:2], scale)
        tip = to_pixels(scene, pose[:2] + 0.35 * np.array([np.cos(pose[2]), np.sin(pose[2])]), scale)
        cv2.circle(img, (int(p[0]), int(p[1])), 4 * scale, (0, 0, 0), -1, cv2.LINE_AA)
        cv2.line(img, (int(p[0]), int(p[1])), (int(tip[0]), int(tip[1])), (0, 0, 0), max(1, scale), cv2.LINE_AA)
    return img


def legend(height: int = 18) -> np.ndarray:
    """A one-row legend image of the class colours."""
    items = [(c.name.lower(), bgr) for c, bgr in CLASS_BGR.items()] + [
        ("margin", MARGIN_BGR), ("trajectory", TRAJ_BGR), ("rays", RAY_BGR)]
    width = 92 * len(items)
    img = np.full((height, width, 3), 255, np.uint8)
    for k, (name, bgr) in enumerate(items):
        x = 92 * k + 4
        cv2.rectangle(img, (x, 3), (x + 12, height - 4), bgr, -1)
        cv2.putText(img, name, (x + 16, height - 5), cv2.FONT_HERSHEY_SIMPLEX, 0.38, (0, 0, 0), 1, cv2.LINE_AA)
    return img
