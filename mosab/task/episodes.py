"""Episode specs: scene, start pose, wanted categories and target positions.

An episode is sampled from a scene alone (not from a world slot), so fixed
evaluation sets are the same for every agent and every run.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from mosab.errors import SceneError
from mosab.sim import geodesic
from mosab.sim.scene import Scene
from mosab.task.config import TaskConfig


@dataclass(frozen=True)
class Episode:
    scene_index: int
    start: tuple[float, float, float]  # x, y, yaw
    categories: tuple[int, ...]  # wanted target categories, one per target
    targets: tuple[tuple[float, float], ...]  # target centres (x, y), aligned with categories
    distractors: tuple[tuple[int, float, float], ...] = ()  # (category, x, y): placed but unwanted

    @property
    def k(self) -> int:
        return len(self.categories)


def sample_episode(scene: Scene, scene_index: int, cfg: TaskConfig, rng: np.random.Generator,
                   k: int | None = None) -> Episode:
    """Start uniform on free space, ``k`` categories without replacement, each
    target on a traversable cell >= ``min_start_dist_m`` geodesic from the start
    and >= ``min_target_sep_m`` from the others."""
    lo, hi = cfg.k_range()
    k = int(rng.integers(lo, hi + 1)) if k is None else int(k)
    n_place = cfg.num_categories if cfg.all_categories_present else k
    free = np.flatnonzero(scene.traversable)
    width = scene.shape[1]
    for _ in range(cfg.placement_tries):
        start_cell = free[rng.integers(len(free))]
        start_rc = np.array([[start_cell // width, start_cell % width]])
        dist = geodesic.distance_field(scene.traversable, start_rc, scene.cell_m)
        far = np.flatnonzero(np.isfinite(dist.ravel()) & (dist.ravel() >= cfg.min_start_dist_m))
        cells = _spread(far, width, scene.cell_m, n_place, cfg.min_target_sep_m, rng)
        if cells is None:
            continue
        xy = scene.cell_to_world(np.stack([cells // width, cells % width], -1))
        start_xy = scene.cell_to_world(start_rc[0])
        cats = rng.permutation(cfg.num_categories)[:n_place]
        yaw = float(rng.uniform(-np.pi, np.pi))
        return Episode(
            scene_index, (float(start_xy[0]), float(start_xy[1]), yaw),
            tuple(int(c) for c in cats[:k]), tuple((float(x), float(y)) for x, y in xy[:k]),
            tuple((int(c), float(x), float(y)) for c, (x, y) in zip(cats[k:], xy[k:])))
    raise SceneError(
        f"scene {scene.name!r} ({scene.free_area_m2:.1f} m² traversable): free space cannot hold {n_place} "
        f"targets >= {cfg.min_start_dist_m} m from the start and {cfg.min_target_sep_m} m apart "
        f"({cfg.placement_tries} tries); lower task.k_max or the distances")


def _spread(candidates: np.ndarray, width: int, cell_m: float, n: int, min_sep_m: float,
            rng: np.random.Generator, tries_per_target: int = 64) -> np.ndarray | None:
    """Pick ``n`` cells of ``candidates`` pairwise >= ``min_sep_m`` apart (random, rejection)."""
    if len(candidates) < n:
        return None
    chosen: list[int] = []
    for _ in range(n):
        picks = candidates[rng.integers(len(candidates), size=tries_per_target)]
        rc = np.stack([picks // width, picks % width], -1).astype(np.float64)
        ok = np.ones(len(picks), bool)
        for c in chosen:
            ok &= np.hypot(rc[:, 0] - c // width, rc[:, 1] - c % width) * cell_m >= min_sep_m
        if not ok.any():
            return None
        chosen.append(int(picks[np.argmax(ok)]))
    return np.array(chosen, np.int64)


def episode_set(scenes, cfg: TaskConfig, episodes_per_scene: int, seed: int, k: int | None = None) -> list[Episode]:
    """A fixed, seeded list of episodes: ``episodes_per_scene`` per scene, with k
    spread evenly over [k_min, k_max] (or fixed) across the whole set, identical for
    every agent.  k cycles through the set, not within each scene: 3 episodes per
    scene with k = 1-6 give every k 10 times over 20 scenes, not k = 1-3 only."""
    lo, hi = (k, k) if k else cfg.k_range()
    ks = np.arange(lo, hi + 1)
    out = []
    for s in range(len(scenes)):
        rng = np.random.default_rng(np.random.SeedSequence([seed, s]))
        for i in range(episodes_per_scene):
            out.append(sample_episode(scenes[s], s, cfg, rng, int(ks[(s * episodes_per_scene + i) % len(ks)])))
    return out


class SceneSubset:
    """The first ``count`` scenes of a source (episode scene indices stay valid)."""

    def __init__(self, scenes, count: int):
        self.scenes, self.count = scenes, min(int(count), len(scenes))

    def __len__(self) -> int:
        return self.count

    def __getitem__(self, i: int):
        if not 0 <= i < self.count:
            raise IndexError(i)
        return self.scenes[i]
