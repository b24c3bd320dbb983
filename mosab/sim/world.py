"""The batched world: N differential-drive robots in N scenes, stepped as arrays.

Each env slot holds a copy of its scene in fixed buffers ``[N, Hmax, Wmax]``
(grown when a larger scene arrives), so every kernel works on plain arrays with
no Python loop over robots, rays or cells.  Goals (the task's targets) are discs
that the camera sees but that never block rays or the robot; each goal has a
metric geodesic field (distances, SPL) and a clearance-penalised one (waypoints).
"""
from __future__ import annotations

from dataclasses import dataclass, field, fields
from typing import Sequence

import numpy as np

from mosab.errors import ConfigError
from mosab.sim import geodesic, kernels
from mosab.sim.scene import BLOCKS_RAY, Scene, SceneError


@dataclass(frozen=True)
class RobotConfig:
    """LoCoBot-like differential drive: v = a0 * max_linear, w = a1 * max_angular."""

    radius_m: float = 0.18
    max_linear_mps: float = 0.5
    max_angular_rps: float = 1.0
    control_hz: float = 10.0
    substeps: int = 4  # collision checks per control step (0.0125 m apart at full speed)


@dataclass(frozen=True)
class CameraConfig:
    """2D semantic depth scan: per ray the hit distance and hit class."""

    num_rays: int = 128
    fov_deg: float = 79.0
    min_range_m: float = 0.05
    max_range_m: float = 5.6
    offset_m: float = 0.0  # camera ahead of the robot centre


@dataclass(frozen=True)
class GeodesicConfig:
    """Geodesic fields and the long-horizon waypoint label."""

    connectivity: int = 8  # 8 or 16 (knight moves: ~2.7% metric error instead of ~8%)
    margin_m: float = 0.2  # waypoint paths keep this clearance where the passage allows
    penalty: float = 4.0  # extra cost factor at zero clearance (0 disables the margin)
    label: str = "sight"  # sight: first leg of the string-pulled path (any angle) | grid: the grid walk
    sight_horizon_m: float = 4.0  # sight: how far along the path to look for its first corner
    waypoint_m: float = 0.5  # grid: lookahead along the path
    num_bins: int = 12


@dataclass(frozen=True)
class WorldConfig:
    num_envs: int = 16
    cell_m: float = 0.033
    max_goals: int = 6
    goal_radius_m: float = 0.15  # visible disc of a target object
    robot: RobotConfig = field(default_factory=RobotConfig)
    camera: CameraConfig = field(default_factory=CameraConfig)
    geodesic: GeodesicConfig = field(default_factory=GeodesicConfig)

    @classmethod
    def from_dict(cls, d) -> "WorldConfig":
        """Build from a mapping (the ``world`` config node); unknown keys and values
        of the wrong type are errors that name the key (the ranges: mosab/guard.py)."""
        subs = {"robot": RobotConfig, "camera": CameraConfig, "geodesic": GeodesicConfig}
        d = _typed(cls, dict(d), "world")
        for key, sub in subs.items():
            if key in d:
                d[key] = sub(**_typed(sub, dict(d[key]), f"world.{key}"))
        return cls(**d)


def _typed(cls, d: dict, prefix: str) -> dict:
    """Check keys against ``cls``'s fields and coerce int/float values."""
    types = {f.name: f.type for f in fields(cls)}
    unknown = sorted(set(d) - set(types))
    if unknown:
        raise ConfigError(f"unknown key(s) {', '.join(f'{prefix}.{k}' for k in unknown)}; "
                          f"known: {', '.join(sorted(types))}")
    for key, value in d.items():
        kind = {"int": int, "float": float}.get(types[key])
        if kind is None:
            continue
        try:
            if isinstance(value, bool) or (kind is int and float(value) != int(float(value))):
                raise ValueError
            d[key] = kind(value)
        except (TypeError, ValueError):
            raise ConfigError(f"{prefix}.{key} must be {types[key]}, got {value!r}") from None
    return d


@dataclass
class Scan:
    """One camera scan of every env (views into the world's buffers: copy to keep)."""

    depth: np.ndarray  # float32 [N, R] metres, clipped to [min_range, max_range]
    hit_class: np.ndarray  # int16 [N, R], -1 = nothing within range
    cells: np.ndarray  # int32 [N, R, S] flat index r * Wmax + c of cells along each ray
    count: np.ndarray  # int16 [N, R] valid entries of ``cells`` (up to and incl. the hit)
    goal_seen: np.ndarray  # bool [N, G] a goal disc was crossed by a ray this step


class World:
    """N robots in N scene slots; scenes come from a pool (a scene source or a list)."""

    def __init__(self, scenes: Sequence[Scene], config: WorldConfig = WorldConfig(), seed: int = 0):
        if len(scenes) == 0:
            raise SceneError("the world needs at least one scene")
        self.scenes, self.config = scenes, config
        self.rng = np.random.default_rng(seed)
        n, cam = config.num_envs, config.camera
        self.num_envs = n
        self.scene_index = np.zeros(n, np.int64)
        self.pose = np.zeros((n, 3), np.float64)
        self.h = np.zeros(n, np.int32)
        self.w = np.zeros(n, np.int32)
        self.origin = np.zeros((n, 2), np.float64)
        self.classes = np.zeros((n, 1, 1), np.uint8)
        self.trav = np.zeros((n, 1, 1), np.bool_)
        # per-step outputs
        self.collided = np.zeros(n, np.bool_)
        self.step_dist = np.zeros(n, np.float64)
        self.collision_count = np.zeros(n, np.int64)
        self.path_length = np.zeros(n, np.float64)
        self._rays = kernels.max_cells_per_ray(cam.max_range_m + cam.offset_m, config.cell_m)
        g = config.max_goals
        self.goal_xy = np.zeros((n, g, 2), np.float64)
        self.goal_active = np.zeros((n, g), np.bool_)
        self.goal_radius = np.full((n, g), config.goal_radius_m, np.float64)
        self.fields = np.zeros((n, g, 1, 1), np.float32)  # metric geodesic, m
        self.fields_pen = self.fields  # clearance-penalised (same array when disabled)
        self._scan = Scan(np.zeros((n, cam.num_rays), np.float32), np.zeros((n, cam.num_rays), np.int16),
                          np.zeros((n, cam.num_rays, self._rays), np.int32),
                          np.zeros((n, cam.num_rays), np.int16), np.zeros((n, g), np.bool_))
        self._free_cells: dict[int, np.ndarray] = {}
        self.load_scenes(np.arange(n), self.rng.integers(len(scenes), size=n))
        self.reset_poses(np.arange(n))

    # -- scenes and poses ---------------------------------------------------
    def load_scenes(self, env_ids: np.ndarray, scene_indices: np.ndarray) -> None:
        """Copy scenes into the given env slots (growing the buffers if needed)."""
        env_ids = np.asarray(env_ids, np.int64)
        loaded = [self.scenes[int(i)] for i in scene_indices]
        for s in loaded:
            if abs(s.cell_m - self.config.cell_m) > 1e-9:
                raise SceneError(f"scene {s.name!r} has cell {s.cell_m} m, the world uses {self.config.cell_m} m")
        need_h = max([s.shape[0] for s in loaded] + [self.classes.shape[1]])
        need_w = max([s.shape[1] for s in loaded] + [self.classes.shape[2]])
        if (need_h, need_w) != self.classes.shape[1:]:
            self._grow(need_h, need_w)
        for e, i, s in zip(env_ids, scene_indices, loaded):  # a copy per reset, not per step
            h, w = s.shape
            self.classes[e] = 0
            self.trav[e] = False
            self.classes[e, :h, :w] = s.classes
            self.trav[e, :h, :w] = s.traversable
            self.h[e], self.w[e], self.origin[e] = h, w, s.origin
            self.scene_index[e] = int(i)
        self.goal_active[env_ids] = False

    def _grow(self, hmax: int, wmax: int) -> None:
        def grown(a: np.ndarray, lead: int) -> np.ndarray:
            out = np.zeros(a.shape[:lead] + (hmax, wmax), a.dtype)
            out[..., : a.shape[-2], : a.shape[-1]] = a
            return out

        self.classes, self.trav = grown(self.classes, 1), grown(self.trav, 1)
        share = self.fields_pen is self.fields
        self.fields = grown(self.fields, 2)
        self.fields_pen = self.fields if share else grown(self.fields_pen, 2)

    def state_dict(self) -> dict:
        """Everything that changes while stepping, as numpy arrays and plain values.
        The scene grids and the goals' geodesic fields are not stored: loading
        copies the scenes again and recomputes the fields (both deterministic)."""
        return {"scene_index": self.scene_index.copy(), "pose": self.pose.copy(), "collided": self.collided.copy(),
                "step_dist": self.step_dist.copy(), "collision_count": self.collision_count.copy(),
                "path_length": self.path_length.copy(), "goal_xy": self.goal_xy.copy(),
                "num_goals": self.goal_active.sum(1), "buffer": list(self.classes.shape[1:]),
                "scenes": [self.scene(e).name for e in range(self.num_envs)], "rng": self.rng.bit_generator.state}

    def load_state_dict(self, st: dict) -> None:
        n = self.num_envs
        if len(st["pose"]) != n:
            raise ValueError(f"world state holds {len(st['pose'])} envs, this world has {n}")
        hmax, wmax = (max(a, b) for a, b in zip(st["buffer"], self.classes.shape[1:]))
        if (hmax, wmax) != self.classes.shape[1:]:
            self._grow(hmax, wmax)  # the same buffer size as when saved
        self.load_scenes(np.arange(n), np.asarray(st["scene_index"]))
        names = [self.scene(e).name for e in range(n)]
        if names != list(st["scenes"]):
            raise ValueError(f"the scene source differs: env scenes {names[:3]}... vs {list(st['scenes'])[:3]}...")
        for e in range(n):
            self.set_goals(e, st["goal_xy"][e, : int(st["num_goals"][e])])
        for key in ("pose", "collided", "step_dist", "collision_count", "path_length", "goal_xy"):
            getattr(self, key)[:] = st[key]
        self.rng.bit_generator.state = st["rng"]

    def scene(self, env: int) -> Scene:
        return self.scenes[int(self.scene_index[env])]

    def free_cells(self, env: int) -> np.ndarray:
        """[M] flat (row * w + col) indices of the traversable cells of env's scene (cached)."""
        i = int(self.scene_index[env])
        if i not in self._free_cells:
            self._free_cells[i] = np.flatnonzero(self.scenes[i].traversable)
        return self._free_cells[i]

    def sample_free_xy(self, env: int, count: int = 1) -> np.ndarray:
        """[count, 2] uniform positions on traversable cells of env's scene (cell centres
        jittered inside the cell)."""
        s = self.scene(env)
        flat = self.rng.choice(self.free_cells(env), size=count)
        rc = np.stack([flat // s.shape[1], flat % s.shape[1]], -1).astype(np.float64)
        rc += self.rng.uniform(-0.45, 0.45, size=rc.shape)
        return s.cell_to_world(rc)

    def reset_poses(self, env_ids: np.ndarray, poses: np.ndarray | None = None) -> None:
        """Place robots: given poses, or uniform over free space with uniform yaw."""
        env_ids = np.asarray(env_ids, np.int64)
        if poses is None:
            poses = np.zeros((len(env_ids), 3))
            for k, e in enumerate(env_ids):
                poses[k, :2] = self.sample_free_xy(int(e))[0]
            poses[:, 2] = self.rng.uniform(-np.pi, np.pi, len(env_ids))
        poses = np.asarray(poses, np.float64).reshape(len(env_ids), 3)
        rc = self.cells(poses[:, :2], env_ids)
        ok = self.trav[env_ids, rc[:, 0].clip(0, self.trav.shape[1] - 1), rc[:, 1].clip(0, self.trav.shape[2] - 1)]
        ok &= (rc[:, 0] >= 0) & (rc[:, 0] < self.h[env_ids]) & (rc[:, 1] >= 0) & (rc[:, 1] < self.w[env_ids])
        if not ok.all():
            bad = env_ids[~ok]
            raise ValueError(f"start pose(s) of env(s) {bad.tolist()} are not on traversable cells")
        self.pose[env_ids] = poses
        self.collided[env_ids] = False
        self.collision_count[env_ids] = 0
        self.path_length[env_ids] = 0.0

    def cells(self, xy: np.ndarray, env_ids: np.ndarray | None = None) -> np.ndarray:
        """[M, 2] world xy -> [M, 2] (row, col) in the given envs' grids."""
        env_ids = np.arange(self.num_envs) if env_ids is None else env_ids
        o = self.origin[env_ids]
        col = np.floor((xy[:, 0] - o[:, 0]) / self.config.cell_m)
        row = np.floor((xy[:, 1] - o[:, 1]) / self.config.cell_m)
        return np.stack([row, col], -1).astype(np.int64)

    # -- stepping -----------------------------------------------------------
    def step(self, actions: np.ndarray) -> np.ndarray:
        """Apply ``actions`` [N, 2] in [-1, 1] (linear, angular) for one control step.

        Returns the per-env collision flag; ``collision_count`` and ``path_length``
        accumulate since the last :meth:`reset_poses`."""
        a = np.clip(np.asarray(actions, np.float64).reshape(self.num_envs, 2), -1.0, 1.0)
        r = self.config.robot
        v = a[:, 0] * r.max_linear_mps
        w = a[:, 1] * r.max_angular_rps
        kernels.integrate_motion(self.pose, v, w, 1.0 / r.control_hz, r.substeps, self.trav, self.h, self.w,
                                 self.origin, self.config.cell_m, self.collided, self.step_dist)
        self.collision_count += self.collided
        self.path_length += self.step_dist
        return self.collided

    def scan(self) -> Scan:
        """Cast the camera rays of every env from the current poses."""
        c, s = self.config.camera, self._scan
        kernels.cast_rays(self.pose, self.classes, self.h, self.w, self.origin, self.config.cell_m, BLOCKS_RAY,
                          np.deg2rad(c.fov_deg), c.num_rays, c.max_range_m, c.offset_m,
                          self.goal_xy, self.goal_radius, self.goal_active,
                          s.depth, s.hit_class, s.cells, s.count, s.goal_seen)
        np.clip(s.depth, c.min_range_m, c.max_range_m, out=s.depth)
        return s

    @property
    def last_scan(self) -> Scan:
        """The result of the last :meth:`scan` (e.g. the task's, inside its step)."""
        return self._scan

    def ray_angles(self) -> np.ndarray:
        """[R] ray angles relative to the heading (ray 0 leftmost)."""
        c = self.config.camera
        half = np.deg2rad(c.fov_deg) / 2
        return np.linspace(half, -half, c.num_rays)

    # -- goals, geodesics and the waypoint label ---------------------------
    def set_goals(self, env: int, goals_xy: np.ndarray) -> None:
        """Place up to ``max_goals`` goals in ``env`` and compute their geodesic fields
        (reset time, not the hot path)."""
        goals_xy = np.asarray(goals_xy, np.float64).reshape(-1, 2)
        g = self.config
        if len(goals_xy) > g.max_goals:
            raise ValueError(f"{len(goals_xy)} goals > world.max_goals={g.max_goals}")
        self._ensure_fields()
        s = self.scene(env)
        rc = s.world_to_cell(goals_xy)
        self.goal_active[env] = False
        self.goal_xy[env, : len(goals_xy)] = goals_xy
        self.goal_active[env, : len(goals_xy)] = True
        clearance = s.clearance_m()
        gc = g.geodesic
        h, w = s.shape
        for k, cell in enumerate(rc):
            if not (0 <= cell[0] < h and 0 <= cell[1] < w and s.traversable[cell[0], cell[1]]):
                raise ValueError(f"goal {k} of env {env} at {goals_xy[k].tolist()} is not on a traversable cell")
            src = cell[None]
            self.fields[env, k, :h, :w] = geodesic.distance_field(s.traversable, src, s.cell_m,
                                                                  connectivity=gc.connectivity)
            if self.fields_pen is not self.fields:
                self.fields_pen[env, k, :h, :w] = geodesic.distance_field(
                    s.traversable, src, s.cell_m, clearance, gc.margin_m, gc.penalty, gc.connectivity)

    def _ensure_fields(self) -> None:
        shape = (self.num_envs, self.config.max_goals) + self.classes.shape[1:]
        if self.fields.shape != shape:
            self.fields = np.full(shape, np.inf, np.float32)
            gc = self.config.geodesic
            use_pen = gc.penalty > 0 and gc.margin_m > 0
            self.fields_pen = np.full(shape, np.inf, np.float32) if use_pen else self.fields

    def goal_distances(self) -> np.ndarray:
        """[N, G] geodesic distance (m) from each robot to each goal (inf if inactive)."""
        d = geodesic.lookup(self.fields, self.h, self.w, self.origin, self.config.cell_m, self.pose)
        return np.where(self.goal_active, d, np.inf)

    def waypoint(self, goal: np.ndarray, lookahead_m: float | None = None
                 ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The label's waypoint on the clearance-aware shortest path to goal ``goal[N]``
        of each env: (xy [N,2], angle [N] rad in the robot frame, CCW positive,
        bin [N] with bin 0 centred straight ahead).  ``geodesic.label``: ``sight``
        (:func:`geodesic.sight_waypoint`) or ``grid``, the point ``waypoint_m`` (or
        ``lookahead_m``) along the grid walk."""
        gc = self.config.geodesic
        goal = np.asarray(goal, np.int64)
        if gc.label == "sight" and lookahead_m is None:
            xy = geodesic.sight_waypoint(self.fields_pen, goal, self.goal_xy, self.trav, self.h, self.w,
                                         self.origin, self.config.cell_m, self.pose, gc.sight_horizon_m)
        else:
            ahead = gc.waypoint_m if lookahead_m is None else lookahead_m
            xy, _ = geodesic.waypoint(self.fields_pen, goal, self.trav, self.h, self.w, self.origin,
                                      self.config.cell_m, self.pose, ahead)
        angle, bins = geodesic.waypoint_bin(xy, self.pose, gc.num_bins)
        return xy, angle, bins
