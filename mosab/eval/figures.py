"""Trajectory pictures of evaluation episodes, after the paper's Figure 4: the
final global semantic map (black unexplored, blue free, green walls, red trace,
grey found targets), the start and the targets numbered in
the order they were found (an unfound target is marked with an x).  Optional
mp4 videos show the map growing step by step."""
from __future__ import annotations

import os
from pathlib import Path

import cv2
import numpy as np

#: Picture height in pixels (maps are scaled up with nearest-neighbour sampling).
HEIGHT = 480
_BLACK, _WHITE = (0, 0, 0), (255, 255, 255)


def _canvas(task, env: int) -> tuple[np.ndarray, float]:
    """BGR true-top-view map of env scaled to about :data:`HEIGHT`, and the scale (px per cell)."""
    rgb = task.map.rgb(task.world, env)[::-1, :, ::-1]
    scale = max(1.0, HEIGHT / rgb.shape[0])
    img = cv2.resize(np.ascontiguousarray(rgb), (int(rgb.shape[1] * scale), int(rgb.shape[0] * scale)),
                     interpolation=cv2.INTER_NEAREST)
    return img, scale


def _px(task, env: int, xy: np.ndarray, scale: float) -> np.ndarray:
    """[..., 2] world xy -> int pixel (x, y) of the flipped, scaled map."""
    w = task.world
    col = (np.asarray(xy)[..., 0] - w.origin[env, 0]) / w.config.cell_m
    row = w.h[env] - (np.asarray(xy)[..., 1] - w.origin[env, 1]) / w.config.cell_m
    return np.round(np.stack([col, row], -1) * scale).astype(np.int32)


def _robot(img, task, env, pose, scale, colour) -> None:
    p = _px(task, env, pose[:2], scale)
    tip = _px(task, env, pose[:2] + 0.4 * np.array([np.cos(pose[2]), np.sin(pose[2])]), scale)
    cv2.circle(img, tuple(int(v) for v in p), 7, colour, -1, cv2.LINE_AA)
    cv2.circle(img, tuple(int(v) for v in p), 7, _BLACK, 1, cv2.LINE_AA)
    cv2.line(img, tuple(int(v) for v in p), tuple(int(v) for v in tip), colour, 2, cv2.LINE_AA)


def episode_figure(task, env: int, start: tuple, found_step: np.ndarray, title: str) -> np.ndarray:
    """BGR picture of env's episode as it ends (call before the slot is reset):
    the map with its trace, the start pose and the targets; ``found_step`` [K]
    is the step each target was found (-1: not found), which gives their numbers."""
    img, scale = _canvas(task, env)
    order = {g: i + 1 for i, g in enumerate(sorted(np.flatnonzero(found_step >= 0), key=lambda g: found_step[g]))}
    for g, xy in enumerate(task.world.goal_xy[env, : len(found_step)]):
        c = tuple(int(v) for v in _px(task, env, xy, scale))
        cv2.circle(img, c, 11, _WHITE, -1, cv2.LINE_AA)
        cv2.circle(img, c, 11, _BLACK, 1, cv2.LINE_AA)
        label = str(order[g]) if g in order else "x"
        cv2.putText(img, label, (c[0] - 5, c[1] + 5), cv2.FONT_HERSHEY_SIMPLEX, 0.5, _BLACK, 1, cv2.LINE_AA)
    _robot(img, task, env, np.asarray(start, np.float64), scale, (0, 200, 255))
    bar = np.full((26, img.shape[1], 3), 255, np.uint8)
    cv2.putText(bar, title, (4, 18), cv2.FONT_HERSHEY_SIMPLEX, 0.5, _BLACK, 1, cv2.LINE_AA)
    return np.vstack([bar, img])


class EpisodeVideo:
    """An mp4 of one env's map with the robot drawn on it, one frame per step
    (written under a temporary name and renamed when closed)."""

    def __init__(self, path: Path, fps: float = 10.0):
        self.path, self.fps, self.writer = Path(path), fps, None
        self.tmp = self.path.with_name(f".{self.path.stem}.tmp{self.path.suffix}")

    def add(self, task, env: int) -> None:
        img, scale = _canvas(task, env)
        _robot(img, task, env, task.world.pose[env], scale, _WHITE)
        if self.writer is None:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            self.size = (img.shape[1], img.shape[0])
            self.writer = cv2.VideoWriter(str(self.tmp), cv2.VideoWriter_fourcc(*"mp4v"), self.fps, self.size)
        self.writer.write(cv2.resize(img, self.size, interpolation=cv2.INTER_NEAREST))

    def close(self) -> None:
        if self.writer is not None:
            self.writer.release()
            os.replace(self.tmp, self.path)
