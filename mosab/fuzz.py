"""World fuzzing: long random rollouts of the task in every scene source, with
the world's invariants checked as it goes (``mosab bench fuzz``; a short version
runs in the test suite, tests/test_fuzz.py).

Checked every step: each robot centre lies on a traversable cell.  Every
``check_every`` steps: the camera's ray cells lie inside the scene, within range
of the camera and transparent up to the last one.  Every ``map_every`` steps and on
every episode's final map: the semantic map marks only cells some ray crossed since
the episode began, the trace disc of a past pose or the disc of a seen target, a
sensed cell carries its scene class, and the pooled map levels equal a
recomputation (a wrong mark stays until the episode ends, so the final map shows
every one; a whole-map check of all envs every 20 steps was 60% of the fuzzer's
time).  At every reset: each goal field is 0 at its
goal, finite exactly on the traversable cells, changes by at most one step cost
between 4-neighbours, satisfies d(g_i, x) <= d(g_i, g_j) + d(g_j, x) on sampled
cells, and the clearance-penalised field is never shorter than the metric one.
An exception is a failure too (the fuzzer then starts a fresh task).
"""
from __future__ import annotations

import math
import traceback
from collections import Counter
from typing import Sequence

import numpy as np
from numba import njit

from mosab.mapping.palette import Code, code_of_class, priority
from mosab.mapping.semantic_map import NUM_LEVELS, _pool_level
from mosab.sim.scene import BLOCKS_RAY
from mosab.sim.world import WorldConfig
from mosab.task.config import TaskConfig
from mosab.task.core import ObsConfig, SearchTask

TOL_M = 1e-4  # float32 fields of up to ~100 m


class Fuzzer:
    """Random rollouts of one :class:`SearchTask`, checking the invariants above."""

    def __init__(self, scenes, world: WorldConfig = WorldConfig(num_envs=8), seed: int = 0, max_steps: int = 300,
                 check_every: int = 20, map_every: int = 100, name: str = ""):
        self.scenes, self.world_cfg, self.seed, self.name = scenes, world, seed, name
        self.max_steps, self.check_every, self.map_every = max_steps, check_every, map_every
        self.failures: Counter = Counter()
        self.examples: list[str] = []
        self.steps = 0  # env steps
        self._start(seed)

    def _start(self, seed: int) -> None:
        self.rng = np.random.default_rng(seed)
        self.task = SearchTask(self.scenes, TaskConfig(max_steps=self.max_steps), self.world_cfg, ObsConfig(), seed)
        n = self.task.num_envs
        self.allowed = np.zeros(self.task.world.classes.shape, bool)  # cells the map may mark, per episode
        self.action = np.zeros((n, 2))
        self.bias = self.rng.uniform(-0.5, 1.0, n)  # forward bias: drive into walls a lot
        self.calls = 0
        self._check_goals(np.arange(n))

    # -- the loop -------------------------------------------------------------
    def run(self, steps: int) -> "Fuzzer":
        """Fuzz until ``steps`` more env steps are done."""
        goal = self.steps + steps
        while self.steps < goal:
            try:
                self.step()
            except Exception as err:  # a failure, not the end of fuzzing
                where = traceback.extract_tb(err.__traceback__)[-1]
                self._fail("exception", -1, f"{type(err).__name__}: {err} ({where.filename}:{where.lineno})")
                self.steps += self.task.num_envs
                self._start(int(self.rng.integers(2**31)))
        return self

    def step(self) -> None:
        t, w = self.task, self.task.world
        n = t.num_envs
        change = self.rng.random(n) < 0.1  # actions held for ~10 steps, then redrawn
        a = self.rng.uniform(-1, 1, (n, 2))
        a[:, 0] = np.clip(a[:, 0] + self.bias, -1, 1)
        self.action[change] = a[change]
        _, terminated, truncated, _ = t.step(self.action)
        self.steps += n
        self.calls += 1
        self._record()
        self._check_pose()
        if self.calls % self.check_every == 0:
            self._check_scan()
        ended = np.flatnonzero(terminated | truncated)
        self._check_map(None if self.calls % self.map_every == 0 else ended)
        if len(ended):
            t.reset(ended)
            self.allowed[ended] = False
            self._check_goals(ended)

    def _fail(self, kind: str, env: int, detail: str) -> None:
        self.failures[kind] += 1
        if len(self.examples) < 10:
            scene = self.task.world.scene(env).name if env >= 0 else "-"
            self.examples.append(f"{kind}: {self.name} env {env} ({scene}) after {self.steps} steps: {detail}")

    # -- what the map may know ---------------------------------------------------
    def _record(self) -> None:
        """Mark this step's ray cells and the trace square around each pose as allowed."""
        w = self.task.world
        if self.allowed.shape != w.classes.shape:  # the world's buffers grew
            grown = np.zeros(w.classes.shape, bool)
            grown[:, : self.allowed.shape[1], : self.allowed.shape[2]] = self.allowed
            self.allowed = grown
        n, s = w.num_envs, w.last_scan
        _mark_ray_cells(self.allowed.reshape(n, -1), s.cells, s.count)
        self._mark_squares(w.pose[:, :2], np.arange(n), self.task.map.trace_radius_m, self.allowed)

    def _mark_squares(self, xy: np.ndarray, env: np.ndarray, radius_m: float, out: np.ndarray,
                      world_env: np.ndarray | None = None) -> None:
        """Mark the square of ``radius_m`` (and a cell) around each point in ``out[env]``; ``world_env``:
        the world's env of each point where ``out`` holds a subset of the envs (default ``env``)."""
        w = self.task.world
        k = int(math.ceil(radius_m / w.config.cell_m)) + 1
        rc = w.cells(xy, env if world_env is None else world_env)
        d = np.arange(-k, k + 1)
        r = np.clip(rc[:, 0, None, None] + d[:, None], 0, out.shape[1] - 1)
        c = np.clip(rc[:, 1, None, None] + d[None, :], 0, out.shape[2] - 1)
        out[env[:, None, None], r, c] = True

    # -- invariants -----------------------------------------------------------------
    def _check_pose(self) -> None:
        w = self.task.world
        rc = w.cells(w.pose[:, :2])
        n = np.arange(w.num_envs)
        inside = (rc[:, 0] >= 0) & (rc[:, 0] < w.h) & (rc[:, 1] >= 0) & (rc[:, 1] < w.w)
        ok = inside & w.trav[n, rc[:, 0].clip(0, w.trav.shape[1] - 1), rc[:, 1].clip(0, w.trav.shape[2] - 1)]
        for e in np.flatnonzero(~ok):
            self._fail("pose_off_traversable", int(e), f"pose {w.pose[e].round(4).tolist()} in cell {rc[e].tolist()}")

    def _check_scan(self) -> None:
        w, cam = self.task.world, self.task.world.config.camera
        s, wmax, cell = w.last_scan, w.classes.shape[2], w.config.cell_m
        reach = cam.max_range_m + abs(cam.offset_m) + 1.5 * cell
        for e in range(w.num_envs):
            count = s.count[e].astype(np.int64)
            valid = np.arange(s.cells.shape[2]) < count[:, None]
            cells = s.cells[e][valid].astype(np.int64)
            r, c = cells // wmax, cells % wmax
            if ((r >= w.h[e]) | (c >= w.w[e])).any():
                self._fail("ray_outside_scene", e, f"{int(((r >= w.h[e]) | (c >= w.w[e])).sum())} cells")
                continue
            x = w.origin[e, 0] + (c + 0.5) * cell - w.pose[e, 0]
            y = w.origin[e, 1] + (r + 0.5) * cell - w.pose[e, 1]
            if (np.hypot(x, y) > reach).any():
                self._fail("ray_beyond_range", e, f"a ray cell {np.hypot(x, y).max():.2f} m away (range {reach:.2f})")
            # every cell but a ray's last one lets the ray through
            last = np.zeros_like(valid)
            last[np.arange(len(count)), np.maximum(count - 1, 0)] = count > 0
            opaque = BLOCKS_RAY[w.classes[e].reshape(-1)[s.cells[e][valid & ~last]]]
            if opaque.any():
                self._fail("ray_through_wall", e, f"{int(opaque.sum())} blocking cells before a ray's end")

    def _check_map(self, envs: np.ndarray | None = None) -> None:
        """The map invariants of the envs ``envs`` (None: all)."""
        t, w = self.task, self.task.world
        m = t.map
        envs = np.arange(w.num_envs) if envs is None else np.asarray(envs, np.int64)
        if not len(envs):
            return
        allowed = self.allowed[envs]  # a copy: the target discs below are this check's only
        env, goal = np.nonzero(m.seen[envs] & w.goal_active[envs])
        if len(env):
            self._mark_squares(w.goal_xy[envs[env], goal], env, float(w.config.goal_radius_m), allowed, envs[env])
        codes = m.codes[envs]
        unseen = (codes != Code.UNEXPLORED) & ~allowed
        sensed = (codes != Code.UNEXPLORED) & (codes < Code.TARGET_0)
        wrong = sensed & (codes != code_of_class[w.classes[envs]])
        for i in np.flatnonzero(unseen.any((1, 2))):
            self._fail("map_marks_unseen_cell", int(envs[i]), f"{int(unseen[i].sum())} cells no ray reached")
        for i in np.flatnonzero(wrong.any((1, 2))):
            self._fail("map_wrong_class", int(envs[i]), f"{int(wrong[i].sum())} cells")
        for lv in range(1, NUM_LEVELS):
            ref = np.zeros_like(m.levels[lv][envs])
            _pool_level(ref, np.ascontiguousarray(m.levels[lv - 1][envs]), priority)
            for i in np.flatnonzero((ref != m.levels[lv][envs]).any((1, 2))):
                self._fail("map_pooled_level_stale", int(envs[i]), f"level {lv}")

    def _check_goals(self, env_ids: Sequence[int]) -> None:
        w = self.task.world
        gc, cell = w.config.geodesic, w.config.cell_m
        for e in np.asarray(env_ids, np.int64):
            e = int(e)
            s, k = w.scene(e), int(w.goal_active[e].sum())
            h, wd = s.shape
            f = w.fields[e, :k, :h, :wd]
            goals = s.world_to_cell(w.goal_xy[e, :k])
            at_goal = f[np.arange(k), goals[:, 0], goals[:, 1]]
            if (np.abs(at_goal) > TOL_M).any():
                self._fail("field_not_zero_at_goal", e, f"{at_goal.tolist()}")
            if (np.isfinite(f) != s.traversable[None]).any():
                self._fail("field_finite_off_traversable", e, f"{int((np.isfinite(f) != s.traversable).sum())} cells")
            pen = w.fields_pen[e, :k, :h, :wd] if w.fields_pen is not w.fields else None
            for field, step in ((f, cell), (pen, cell * (1 + gc.penalty))):
                if field is None:
                    continue
                for a, b in ((field[:, 1:], field[:, :-1]), (field[:, :, 1:], field[:, :, :-1])):
                    both = np.isfinite(a) & np.isfinite(b)
                    jump = np.abs(a[both] - b[both])
                    if (jump > step + TOL_M).any():
                        self._fail("field_jump_between_neighbours", e, f"{jump.max():.4f} m > {step:.4f}")
            if pen is not None and (pen < f - TOL_M).any():
                self._fail("penalised_field_shorter", e, f"{float((f - pen).max()):.4f} m")
            free = np.flatnonzero(s.traversable)
            x = free[self.rng.integers(len(free), size=min(256, len(free)))]
            fx = f.reshape(k, -1)[:, x]  # [k, M]
            g_to_g = f[:, goals[:, 0], goals[:, 1]]  # [i, j] = d(g_i, g_j)
            excess = fx[:, None, :] - (g_to_g[:, :, None] + fx[None, :, :])  # d(g_i,x) - d(g_i,g_j) - d(g_j,x)
            if (excess > TOL_M).any():
                self._fail("triangle_inequality", e, f"{float(excess.max()):.5f} m")


@njit(cache=True)
def _mark_ray_cells(allowed, cells, count):
    """allowed[n, cells[n, r, i]] = True for the first count[n, r] cells of each ray (a fancy
    index over [N, R, S] masks cost the fuzzer a fifth of its time)."""
    for n in range(cells.shape[0]):
        for r in range(cells.shape[1]):
            for i in range(count[n, r]):
                allowed[n, cells[n, r, i]] = True


def fuzz(sources: dict, steps: int, world: WorldConfig, seed: int = 0, chunk: int = 2000) -> dict:
    """Fuzz ``steps`` env steps spread evenly over ``sources`` (name -> scenes)."""
    fuzzers = [Fuzzer(scenes, world, seed + i, name=name) for i, (name, scenes) in enumerate(sources.items())]
    per = -(-steps // len(fuzzers))
    done = 0
    while done < per:
        for fz in fuzzers:
            fz.run(min(chunk, per - done))
        done += min(chunk, per - done)
    failures = sum((fz.failures for fz in fuzzers), Counter())
    return {"what": "fuzz", "steps": int(sum(fz.steps for fz in fuzzers)), "sources": list(sources),
            "num_envs": world.num_envs, "failures": int(sum(failures.values())), "failure_kinds": dict(failures),
            "examples": [x for fz in fuzzers for x in fz.examples][:10]}
