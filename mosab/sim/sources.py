"""Scene sources, registered as ``scene_source`` and chosen by ``scenes.source``.

A source is an indexable, lazily generated pool of :class:`Scene` objects.
"""
from __future__ import annotations

import warnings
from functools import lru_cache
from pathlib import Path
from typing import Protocol, Sequence

import numpy as np

from mosab.registry import get, register
from mosab.sim import igibson
from mosab.sim.scene import Scene, SceneError

#: Repository root when running from a source checkout (where ../shared lives).
REPO_ROOT = Path(__file__).resolve().parents[2]


class SceneSource(Protocol):
    def __len__(self) -> int: ...
    def __getitem__(self, index: int) -> Scene: ...
    @property
    def names(self) -> list[str]: ...


@register("scene_source", "procedural")
class ProceduralSource:
    """Seeded procedural apartments; disjoint seed families per split (train/test)."""

    def __init__(self, split: str = "train", num_scenes: int = 100, base_seed: int = 0,
                 cell_m: float = 0.033, robot_radius_m: float = 0.18, apartment: dict | None = None,
                 cache_size: int = 256):
        from mosab.sim.procedural import ApartmentConfig, apartment_seed

        if num_scenes < 1:
            raise SceneError(f"scenes.num_scenes must be >= 1, got {num_scenes}")
        try:
            self.config = ApartmentConfig(cell_m=cell_m, robot_radius_m=robot_radius_m, **(apartment or {}))
        except TypeError as err:
            raise SceneError(f"scenes.apartment: {err}") from None
        apartment_seed(split, 0, base_seed)  # validates the split name
        self.split, self.num_scenes, self.base_seed = split, num_scenes, base_seed
        self._load = lru_cache(maxsize=cache_size)(self._generate)

    def _generate(self, index: int) -> Scene:
        from mosab.sim.procedural import apartment_seed, generate_apartment

        seed = apartment_seed(self.split, index, self.base_seed)
        return generate_apartment(seed, self.config, name=self.names[index])

    def __len__(self) -> int:
        return self.num_scenes

    def __getitem__(self, index: int) -> Scene:
        return self._load(index % self.num_scenes)

    @property
    def names(self) -> list[str]:
        return [f"procedural-{self.split}-{i:04d}" for i in range(self.num_scenes)]


@register("scene_source", "igibson")
class IGibsonSource:
    """iGibson 2 floor plans (<root>/<Scene>/layout/floor_trav_no_obj_0.png), the paper's splits."""

    def __init__(self, root: str | Path = "../shared/scenes/igibson", split: str = "train",
                 names: Sequence[str] | None = None, cell_m: float = 0.033,
                 wall_erode_m: float = 0.15, **_ignored):
        self.root = resolve_root(root)
        self._names = igibson.scene_names(self.root, split, list(names) if names else None)
        self.split, self.cell_m, self.wall_erode_m = split, cell_m, wall_erode_m
        self._scenes: dict[int, Scene] = {}

    def __len__(self) -> int:
        return len(self._names)

    def __getitem__(self, index: int) -> Scene:
        index %= len(self._names)
        if index not in self._scenes:
            self._scenes[index] = igibson.load_igibson_scene(
                self.root, self._names[index], self.cell_m, self.wall_erode_m)
        return self._scenes[index]

    @property
    def names(self) -> list[str]:
        return list(self._names)


@register("scene_source", "mix")
class MixedSource:
    """Several sources as one pool, e.g. procedural training apartments and the
    iGibson training floor plans.  Each part is drawn with probability
    ``weight`` (normalised; default: its share of the scenes).  ``split``
    applies to every part (so seen/unseen evaluation switches them all); a part
    with ``optional: true`` whose scene root is missing is left out with a warning."""

    def __init__(self, parts: dict, split: str = "train", cell_m: float = 0.033, robot_radius_m: float = 0.18,
                 **_ignored):
        if not parts:
            raise SceneError("scenes=mix needs scenes.parts, e.g. {procedural: {source: procedural}, ...}")
        self.parts, weights = [], []
        for name, part in dict(parts).items():
            opts = dict(part)
            optional, weight = bool(opts.pop("optional", False)), opts.pop("weight", None)
            opts["split"] = split
            try:
                src = make_source(opts, cell_m, robot_radius_m)
            except SceneError as err:
                if not optional:
                    raise SceneError(f"scenes.parts.{name}: {err}") from None
                warnings.warn(f"scenes=mix: optional part {name!r} left out: {err}", stacklevel=2)
                continue
            self.parts.append(src)
            weights.append(len(src) if weight is None else float(weight))
        if not self.parts:
            raise SceneError("scenes=mix: no part could be loaded")
        self.offsets = np.cumsum([0] + [len(p) for p in self.parts])
        w = np.asarray(weights, float)
        if (w < 0).any() or w.sum() <= 0:
            raise SceneError(f"scenes=mix: part weights must be >= 0 with a positive sum, got {weights}")
        self.weights = w / w.sum()

    def __len__(self) -> int:
        return int(self.offsets[-1])

    def __getitem__(self, index: int) -> Scene:
        index %= len(self)
        part = int(np.searchsorted(self.offsets, index, side="right") - 1)
        return self.parts[part][index - int(self.offsets[part])]

    @property
    def names(self) -> list[str]:
        return [n for p in self.parts for n in p.names]

    def sample_indices(self, rng: np.random.Generator, count: int) -> np.ndarray:
        """Scene indices for ``count`` training episodes: a part by weight, then a scene uniformly in it."""
        part = rng.choice(len(self.parts), size=count, p=self.weights)
        sizes = np.diff(self.offsets)
        return self.offsets[part] + (rng.random(count) * sizes[part]).astype(np.int64)


def sample_scene_indices(scenes, rng: np.random.Generator, count: int) -> np.ndarray:
    """Scene indices for new training episodes: the source's own rule, else uniform."""
    if hasattr(scenes, "sample_indices"):
        return scenes.sample_indices(rng, count)
    return rng.integers(len(scenes), size=count)


def resolve_root(root: str | Path) -> Path:
    """An absolute root as is; a relative one against the working directory, then
    against the repository root (so the default finds ../shared from anywhere)."""
    root = Path(root).expanduser()
    if root.is_absolute():
        return root
    for base in (Path.cwd(), REPO_ROOT):
        if (base / root).is_dir():
            return (base / root).resolve()
    raise SceneError(
        f"scene root {str(root)!r} not found (looked in {Path.cwd()} and {REPO_ROOT}); "
        f"set scenes.root=<dir holding <Scene>/layout/floor_trav_no_obj_0.png>")


def make_source(scenes_cfg, cell_m: float, robot_radius_m: float) -> SceneSource:
    """Build the source named by ``scenes_cfg.source`` (a mapping of its options)."""
    opts = dict(scenes_cfg)
    name = opts.pop("source")
    cls = get("scene_source", name)
    opts.setdefault("cell_m", cell_m)
    if name == "procedural":
        opts.setdefault("robot_radius_m", robot_radius_m)
    try:
        return cls(**opts)
    except TypeError as err:
        raise SceneError(f"scenes={name}: {err}") from None
