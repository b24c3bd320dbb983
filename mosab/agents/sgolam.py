"""SGoLAM (Kim et al. 2021, runner-up of the CVPR 2021 MultiON challenge) for
continuous differential-drive actions and a perfect semantic camera.

The decision rule of the submitted agent (baselines-notes §1.5-1.9, §1.13):

- a 360° turn in place at the start (SGoLAM: 12 x 30°);
- **exploit**: as soon as a still-wanted target is in the map (the semantic
  camera paints it there the moment a ray crosses it: no colour thresholds),
  plan to the nearest one (one Dijkstra field seeded on every seen target, so
  "nearest" is by path length);
- **explore** otherwise: frontier cells are known-free cells with an unexplored
  cell and no obstacle in their 4-neighbourhood, restricted to the robot's
  connected free space; 8-connected clusters; go to the medoid of the
  **largest** cluster, re-chosen at every replan as the original re-chooses it
  every step (no frontier at all: a random action, as the original);
- unknown cells are planned as free (optimistic), obstacles are inflated by
  the robot radius and plans keep ``margin_m`` of clearance where the passage
  allows; the plan is followed by :mod:`mosab.agents.follower` (turn in place
  beyond 20°, replanned at ``replan_hz`` and whenever the seen targets change).

Fixes the notes recommend over the original's weak points (§1.12, §4): a
frontier that stays put once the robot is next to it, cannot be reached on the
inflated map, or keeps the robot from making progress for ``stall_s`` is
blacklisted (the original re-picks it forever); stuck recovery backs up and
turns (continuous control has no per-action "forward did not move" test).

Grids: frontiers on the map's 4x4-cell level (0.13 m, near SGoLAM's 0.1 m:
at 0.033 m the gaps between the 128 rays beyond ~3 m would be read as a
speckle of tiny frontiers); the level pools by priority, so a block is an
obstacle if any of its cells is, and unexplored only if all of them are.
Plans run on 2x2-cell blocks (0.066 m, 4x fewer cells to relax than the full
map), with the obstacles inflated at the full resolution first, as the world
derives traversability, so every door the robot fits through stays open.
Where no frontier is left under SGoLAM's rule, frontier cells beside
obstacles are used (the mouth of a narrow door is next to its jambs), then
everything given up so far.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np

from mosab.agents.base import parse_params, running
from mosab.agents.follower import FollowerConfig, PathFollower, carrot
from mosab.errors import ConfigError
from mosab.mapping.palette import NUM_TARGET_CATEGORIES, Code
from mosab.registry import register
from mosab.sim import geodesic
from mosab.sim.scene import disk

_TARGETS = range(Code.TARGET_0, Code.TARGET_0 + NUM_TARGET_CATEGORIES)
#: Code lookup tables: blocks the robot / known to be free floor / a still-wanted target.
OBSTACLE = np.zeros(256, bool)
OBSTACLE[[Code.WALL, Code.SHELF, Code.SOFA, Code.TABLE, Code.SINK, Code.BED, Code.CABINET]] = True
FREE = np.zeros(256, bool)
FREE[[Code.FREE, Code.DOOR, Code.TRACE, Code.FOUND, *_TARGETS]] = True
TARGET = np.zeros(256, bool)
TARGET[list(_TARGETS)] = True
_CROSS = cv2.getStructuringElement(cv2.MORPH_CROSS, (3, 3))
#: What an env is heading for.
NONE, FRONTIER, GOAL = 0, 1, 2
_PLAN_LEVEL, _FRONTIER_LEVEL = 1, 2  # map levels: 2x2 and 4x4 cells
_MAX_TRIES = 4  # frontier clusters tried per replan before giving up for this replan
_MEDOID_CELLS = 400  # larger clusters are subsampled for the O(n^2) medoid
#: A plan's field is searched only this far (weighted metres) past the robot's own distance: the
#: follower reads it downhill of the robot, which drives at most 0.25 m (x 5 at the full clearance
#: penalty) before the next replan, so its actions are those of the whole-map field.
_HORIZON_SLACK_M = 2.0


@dataclass(frozen=True)
class SGoLAMConfig:
    replan_hz: float = 2.0  # replans per second (and whenever the seen targets change)
    lookahead_m: float = 0.3  # carrot distance along the plan (SGoLAM: 3 cells of 0.1 m)
    inflate_m: float = 0.0  # obstacle inflation beyond the robot radius
    margin_m: float = 0.2  # plans keep this clearance where the passage allows ...
    penalty: float = 4.0  # ... with this extra cost factor at zero clearance
    initial_scan: bool = True  # a 360° turn in place first
    frontier: str = "largest"  # cluster choice: largest (SGoLAM) | nearest (its unused explore_mod)
    target_reach_m: float = 0.5  # plan to any free cell this close to a seen target (found at 1.3 m)
    frontier_reached_m: float = 0.5  # a chosen frontier this close to the robot is given up
    blacklist_m: float = 0.5  # radius of frontier cells given up around a failed goal
    stall_s: float = 10.0  # no stall_m of progress in stall_s towards a frontier: give it up
    stall_m: float = 0.25


@register("agent", "sgolam")
class SGoLAMAgent:
    """SGoLAM: frontier exploration (largest cluster) until a target is seen, then plan to it."""

    needs_observation = False

    def __init__(self, task, seed: int = 0, follower: dict | None = None, **params):
        self.cfg = c = parse_params(SGoLAMConfig, params, "sgolam")
        if c.frontier not in ("largest", "nearest"):
            raise ConfigError(f"agent=sgolam: frontier must be largest or nearest, got {c.frontier!r}")
        if c.replan_hz <= 0 or c.lookahead_m <= 0:
            raise ConfigError("agent=sgolam: replan_hz and lookahead_m must be > 0")
        w = task.world
        r = w.config.robot
        n = task.num_envs
        self.rng = np.random.default_rng(np.random.SeedSequence([seed, 11]))
        self.follower = PathFollower(n, FollowerConfig.from_params(follower, "sgolam"), r.control_hz,
                                     r.max_angular_rps, self.rng)
        self.cell = w.config.cell_m * 2**_PLAN_LEVEL
        self.cell_f = w.config.cell_m * 2**_FRONTIER_LEVEL
        radius = (r.radius_m + c.inflate_m) / w.config.cell_m
        self.kernel = disk(radius)  # at the map's cells
        self.carve = disk(radius / 2**_PLAN_LEVEL + 1.5)  # plan cells: the robot's surroundings are open (it is there)
        self.target_kernel = disk(c.target_reach_m / self.cell)
        self.replan_steps = max(1, int(r.control_hz / c.replan_hz))
        self.scan_steps = math.ceil(2 * math.pi / (r.max_angular_rps / r.control_hz)) if c.initial_scan else 0
        self.stall_steps = round(c.stall_s * r.control_hz)
        g = w.config.max_goals
        self.kind = np.zeros(n, np.int64)
        self.goal_xy = np.zeros((n, 2))
        self.seen = np.zeros((n, g), bool)  # seen & wanted at the last plan
        self.since_plan = np.zeros(n, np.int64)
        self.scan_left = np.zeros(n, np.int64)
        self.stall_xy = np.zeros((n, 2))
        self.stall_t = np.zeros(n, np.int64)
        self.fields = np.full((n, 1, 1, 1), np.inf, np.float32)
        self.trav = np.zeros((n, 1, 1), bool)
        self.blacklist = np.zeros((n, 1, 1), bool)

    # -- bookkeeping --------------------------------------------------------
    def _sync(self, task) -> None:
        """Match the plan and blacklist buffers to the map's levels (they grow with bigger scenes)."""
        lv = task.map.levels
        if self.trav.shape[1:] != lv[_PLAN_LEVEL].shape[1:]:
            n, (hp, wp) = task.num_envs, lv[_PLAN_LEVEL].shape[1:]
            self.fields = np.full((n, 1, hp, wp), np.inf, np.float32)
            self.trav = np.zeros((n, hp, wp), bool)
            self.kind[:] = NONE
        if self.blacklist.shape[1:] != lv[_FRONTIER_LEVEL].shape[1:]:
            self.blacklist = np.zeros((task.num_envs, *lv[_FRONTIER_LEVEL].shape[1:]), bool)

    def reset(self, task, env_ids: np.ndarray) -> None:
        self._sync(task)
        pose = task.world.pose
        self.follower.reset(env_ids, pose)
        self.kind[env_ids] = NONE
        self.fields[env_ids] = np.inf
        self.trav[env_ids] = False
        self.blacklist[env_ids] = False
        self.seen[env_ids] = False
        self.since_plan[env_ids] = self.replan_steps
        self.scan_left[env_ids] = self.scan_steps
        self.stall_xy[env_ids] = pose[env_ids, :2]
        self.stall_t[env_ids] = 0

    def _cell(self, task, level: int) -> tuple[np.ndarray, np.ndarray]:
        """Robot (row, col) on a map level, clipped to the buffers."""
        w = task.world
        size = w.config.cell_m * 2**level
        rc = np.floor((w.pose[:, [1, 0]] - w.origin[:, [1, 0]]) / size).astype(np.int64)
        shape = task.map.levels[level].shape[1:]
        return rc[:, 0].clip(0, shape[0] - 1), rc[:, 1].clip(0, shape[1] - 1)

    # -- acting ---------------------------------------------------------------
    def act(self, task, obs=None):
        self._sync(task)
        w, n = task.world, task.num_envs
        rows = np.arange(n)
        alive = running(task)
        scanning = alive & (self.scan_left > 0)
        self._stall(task, alive & ~scanning)
        seen = task.map.seen & task.wanted
        r, c = self._cell(task, _PLAN_LEVEL)
        at = self.fields[rows, 0, r, c]
        off_plan = (self.kind != NONE) & ~(np.isfinite(at) & (at > 0))  # left the plan's open cells, or at its goal
        need = alive & ~scanning & ((self.since_plan >= self.replan_steps) | (seen != self.seen).any(1) | off_plan)
        for e in np.flatnonzero(need):
            self._plan(task, int(e))
        self.seen[need] = seen[need]
        self.since_plan[need] = 0
        self.since_plan += 1
        hp, wp = (w.h + 1) // 2, (w.w + 1) // 2
        xy, on_plan = carrot(self.fields, np.zeros(n, np.int64), self.trav, hp, wp, w.origin, self.cell, w.pose,
                             self.cfg.lookahead_m)
        error, _ = geodesic.waypoint_bin(xy, w.pose)
        following = alive & ~scanning & (self.kind != NONE) & on_plan
        actions, recovered = self.follower(error, w.pose, following)
        self.since_plan[recovered] = self.replan_steps  # replan after a recovery
        # SGoLAM with nowhere to go: a random action
        lost = alive & ~scanning & ~following
        actions[lost] = self.rng.uniform(-1.0, 1.0, size=(int(lost.sum()), 2))
        actions[scanning] = (0.0, 1.0)
        self.scan_left[scanning] -= 1
        return actions, None

    def _stall(self, task, moving: np.ndarray) -> None:
        """Give up the frontier of a robot that has not moved stall_m in stall_s
        (it dithers between plans or is wedged)."""
        xy = task.world.pose[:, :2]
        progressed = np.hypot(*(xy - self.stall_xy).T) > self.cfg.stall_m
        self.stall_xy[progressed] = xy[progressed]
        self.stall_t[progressed | ~moving] = 0
        self.stall_t[moving & ~progressed] += 1
        stalled = np.flatnonzero((self.stall_t > self.stall_steps) & (self.kind == FRONTIER))
        for e in stalled:
            self._forbid(task, int(e), self.goal_xy[e])
            self.since_plan[e] = self.replan_steps
            self.stall_t[e] = 0

    # -- planning -----------------------------------------------------------------
    def _plan(self, task, e: int) -> None:
        """Choose env e's goal and compute its field on the inflated, optimistic map."""
        w = task.world
        h, wd = int(w.h[e]), int(w.w[e])
        hp, wp = (h + 1) // 2, (wd + 1) // 2
        codes = task.map.levels[_PLAN_LEVEL][e, :hp, :wp]
        r, c = (int(v[e]) for v in self._cell(task, _PLAN_LEVEL))
        # Inflate at the map's own cells (as the world derives traversability) and keep a
        # plan cell open if any of its 2x2 cells is: pooling first would close doors the
        # robot fits through.
        fine = np.ones((2 * hp, 2 * wp), np.uint8)
        fine[:h, :wd] = cv2.dilate(OBSTACLE[task.map.codes[e, :h, :wd]].astype(np.uint8), self.kernel)
        blocked = fine[0::2, 0::2] & fine[0::2, 1::2] & fine[1::2, 0::2] & fine[1::2, 1::2]
        _stamp(blocked, self.carve, r, c, 0)
        trav = blocked == 0
        clearance = cv2.distanceTransform(trav.astype(np.uint8), cv2.DIST_L2, 5) * self.cell
        self.kind[e] = NONE
        self.fields[e] = np.inf
        self.trav[e] = False
        self.trav[e, :hp, :wp] = trav
        targets = TARGET[codes]
        if targets.any():  # exploit: the nearest seen target (by path)
            near = (cv2.dilate(targets.astype(np.uint8), self.target_kernel) > 0) & trav
            field = self._field(trav, np.argwhere(near | targets), clearance, (r, c))
            if np.isfinite(field[r, c]):
                self.kind[e] = GOAL
                self.fields[e, 0, :hp, :wp] = field
                return
        for _ in range(_MAX_TRIES):  # explore: the chosen frontier cluster's medoid
            choice = self._frontier(task, e, trav)
            if choice is None:
                return
            seeds, medoid_xy, cluster = choice
            field = self._field(trav, seeds, clearance, (r, c))
            if np.isfinite(field[r, c]):
                self.kind[e], self.goal_xy[e] = FRONTIER, medoid_xy
                self.fields[e, 0, :hp, :wp] = field
                return
            self.blacklist[e, : cluster.shape[0], : cluster.shape[1]] |= cluster  # unreachable: give it up

    def _field(self, trav: np.ndarray, seeds: np.ndarray, clearance: np.ndarray, robot: tuple[int, int]) -> np.ndarray:
        return geodesic.distance_field(trav, seeds, self.cell, clearance, self.cfg.margin_m, self.cfg.penalty,
                                       horizon_rc=robot, horizon_slack_m=_HORIZON_SLACK_M)

    def _frontier(self, task, e: int, trav: np.ndarray):
        """(plan-level seed cells, medoid xy, the cluster's frontier-level mask) of
        the chosen frontier cluster, or None when no frontier is left."""
        w = task.world
        hf, wf = (int(w.h[e]) + 3) // 4, (int(w.w[e]) + 3) // 4
        codes = task.map.levels[_FRONTIER_LEVEL][e, :hf, :wf]
        r, c = (int(v[e]) for v in self._cell(task, _FRONTIER_LEVEL))
        free = FREE[codes]
        free[max(r - 1, 0):r + 2, max(c - 1, 0):c + 2] = True  # the robot stands on free floor
        unknown = (codes == Code.UNEXPLORED).astype(np.uint8)
        occupied = OBSTACLE[codes].astype(np.uint8)
        _, region = cv2.connectedComponents(free.astype(np.uint8), connectivity=8)
        edge = free & (cv2.dilate(unknown, _CROSS) > 0) & (region == region[r, c])
        strict = edge & (cv2.dilate(occupied, _CROSS) == 0)  # SGoLAM: no obstacle beside a frontier cell
        blacklist = self.blacklist[e, :hf, :wf]
        # Fallbacks, in order: frontier cells beside obstacles (the mouth of a narrow
        # door, around its jamb), then everything given up so far.
        front = next((m for m in (strict & ~blacklist, edge & ~blacklist, strict, edge) if m.any()), edge)
        if (front & blacklist).any():
            blacklist[:] = False
        count, labels, stats, _ = cv2.connectedComponentsWithStats(front.astype(np.uint8), connectivity=8)
        for _ in range(count - 1):
            if self.cfg.frontier == "largest":
                j = 1 + int(np.argmax(stats[1:, cv2.CC_STAT_AREA]))  # ties: the lowest label, as SGoLAM
            else:
                cells = np.argwhere(labels > 0)
                j = int(labels[tuple(cells[np.argmin(np.hypot(cells[:, 0] - r, cells[:, 1] - c))])])
            cluster = labels == j
            labels[cluster] = 0
            stats[j, cv2.CC_STAT_AREA] = -1
            m = _medoid(np.argwhere(cluster))
            medoid_xy = w.origin[e] + (m[::-1] + 0.5) * self.cell_f
            if np.hypot(*(medoid_xy - w.pose[e, :2])) < self.cfg.frontier_reached_m:
                self._forbid(task, e, medoid_xy)  # next to it and it is still there: it cannot be seen
                continue
            seeds = _under(np.array([m]), trav)
            if not len(seeds):
                seeds = _under(np.argwhere(cluster), trav)
            if len(seeds):
                return seeds, medoid_xy, cluster
            blacklist |= cluster
        return None

    def _forbid(self, task, e: int, xy: np.ndarray) -> None:
        """Blacklist the frontier cells within blacklist_m of xy."""
        w = task.world
        rc = np.floor((xy[::-1] - w.origin[e, ::-1]) / self.cell_f).astype(int)
        _stamp(self.blacklist[e], disk(self.cfg.blacklist_m / self.cell_f), rc[0], rc[1], True)


def _stamp(grid: np.ndarray, kernel: np.ndarray, r: int, c: int, value) -> None:
    """grid[kernel centred at (r, c)] = value, clipped to the grid."""
    k = kernel.shape[0] // 2
    r0, c0 = max(r - k, 0), max(c - k, 0)
    r1, c1 = min(r + k + 1, grid.shape[0]), min(c + k + 1, grid.shape[1])
    if r0 < r1 and c0 < c1:
        sub = kernel[r0 - r + k:r1 - r + k, c0 - c + k:c1 - c + k] > 0
        grid[r0:r1, c0:c1][sub] = value


def _medoid(cells: np.ndarray) -> np.ndarray:
    """The cell with the least summed Euclidean distance to the others (subsampled when large)."""
    pts = cells[np.linspace(0, len(cells) - 1, _MEDOID_CELLS).astype(int)] if len(cells) > _MEDOID_CELLS else cells
    d = np.hypot(pts[:, None, 0] - pts[None, :, 0], pts[:, None, 1] - pts[None, :, 1]).sum(1)
    return pts[int(np.argmin(d))]


def _under(cells_f: np.ndarray, trav: np.ndarray) -> np.ndarray:
    """The open plan-level cells under frontier-level cells (each covers 2x2)."""
    sub = (cells_f[:, None, :] * 2 + np.array([[0, 0], [0, 1], [1, 0], [1, 1]])[None]).reshape(-1, 2)
    sub = sub[(sub[:, 0] < trav.shape[0]) & (sub[:, 1] < trav.shape[1])]
    return sub[trav[sub[:, 0], sub[:, 1]]]
