"""Reference agents: the ground-truth oracle and uniform random actions."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from mosab.agents.base import parse_params, running
from mosab.agents.follower import FollowerConfig, PathFollower, carrot
from mosab.registry import register
from mosab.sim import geodesic


@dataclass(frozen=True)
class OracleConfig:
    lookahead_m: float = 0.5  # carrot distance along the ground-truth path (in line of sight)


@register("agent", "oracle")
class OracleAgent:
    """Follows the ground-truth shortest path to the closest remaining target (an upper bound; tests the labels).

    The path is the one the waypoint label is taken from (the world's
    clearance-aware field of the closest remaining target); the carrot is the
    farthest point of it up to ``lookahead_m`` in line of sight."""

    needs_observation = False

    def __init__(self, task, seed: int = 0, follower: dict | None = None, **params):
        self.cfg = parse_params(OracleConfig, params, "oracle")
        r = task.world.config.robot
        self.follower = PathFollower(task.num_envs, FollowerConfig.from_params(follower, "oracle"), r.control_hz,
                                     r.max_angular_rps, np.random.default_rng(np.random.SeedSequence([seed, 7])))

    def reset(self, task, env_ids: np.ndarray) -> None:
        self.follower.reset(env_ids, task.world.pose)

    def act(self, task, obs=None):
        w = task.world
        d = np.where(task.wanted, task.dist, np.inf)
        closest = np.argmin(d, axis=1)
        xy, _ = carrot(w.fields_pen, closest, w.trav, w.h, w.w, w.origin, w.config.cell_m, w.pose,
                       self.cfg.lookahead_m)
        error, _ = geodesic.waypoint_bin(xy, w.pose)
        # At a target the camera has not caught yet (found needs seen): face it.  Only
        # this close: a target within the found distance may still be behind a wall.
        rows = np.arange(task.num_envs)
        unseen = ~task.map.seen[rows, closest] & (d[rows, closest] < self.cfg.lookahead_m)
        facing, _ = geodesic.waypoint_bin(w.goal_xy[rows, closest], w.pose)
        error = np.where(unseen, facing, error)
        actions, _ = self.follower(error, w.pose, running(task))
        return actions, None


@register("agent", "random")
class RandomAgent:
    """Uniform random actions in [-1, 1]^2 (a lower bound)."""

    needs_observation = False

    def __init__(self, task, seed: int = 0):
        self.rng = np.random.default_rng(np.random.SeedSequence([seed, 5]))

    def reset(self, task, env_ids: np.ndarray) -> None:
        pass

    def act(self, task, obs=None):
        return self.rng.uniform(-1.0, 1.0, size=(task.num_envs, 2)), None
