"""The path follower shared by the oracle and SGoLAM: heading error -> (v, w),
with stuck detection and recovery.

SGoLAM's discrete rule (turn 30° unless the waypoint is within 20° of the
heading, else step forward) becomes a continuous controller: turn in place
while the heading error exceeds ``turn_deg``, otherwise drive with
``v ∝ cos(error)`` and ``w ∝ error``.  Continuous control has no "forward did
not move" test per action, so being stuck is a time window: commanded forward
for ``stuck_s`` without ``stuck_m`` of progress.  Recovery backs up for
``backup_s`` and then turns ``recover_turn_deg`` in place, one direction drawn
at random and kept while the robot keeps getting stuck (SGoLAM's 'turn'
protocol keeps its direction across consecutive collisions too).

The point to steer at (the carrot) is the farthest cell, up to a lookahead,
along a path that the straight line from the robot reaches without leaving
the traversable grid (:func:`carrot`): a fixed lookahead cuts door jambs and
corners, and the robot then grinds along the wall.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit, prange

from mosab.agents.base import parse_params
from mosab.sim.batched import batched_kernel
from mosab.sim.geodesic import sight_carrot

#: A linear command above this (normalised units) counts as "commanded forward".
_FORWARD = 0.1


@dataclass(frozen=True)
class FollowerConfig:
    turn_deg: float = 20.0  # turn in place beyond this heading error (SGoLAM: angle_th 0.349 rad)
    k_angular: float = 2.0  # w = k * error (normalised angular command per rad), clipped to [-1, 1]
    speed: float = 1.0  # normalised linear command at zero heading error
    stuck_s: float = 0.5  # commanded forward this long ...
    stuck_m: float = 0.05  # ... with less progress than this: stuck
    backup_s: float = 0.5  # recovery: back up this long ...
    backup_speed: float = 0.5  # ... at this normalised speed
    recover_turn_deg: float = 30.0  # ... then turn this far in place
    keep_sign_s: float = 3.0  # a new recovery this soon after the last keeps its turn direction

    @classmethod
    def from_params(cls, params: dict | None, agent: str) -> "FollowerConfig":
        return parse_params(cls, dict(params or {}), f"{agent} follower")


@batched_kernel
def carrot(fields, goal, trav, h, w_, origin, cell_m, pose, lookahead_m):
    """Carrot of each env on the steepest-descent path of ``fields[n, goal[n]]``
    (``[N, K, H, W]``, any grid of ``cell_m`` cells; ``trav`` ``[N, H, W]`` the
    robot centre's free cells on it): walking the path from the robot's cell for
    up to ``lookahead_m``, the last cell in line of sight of the robot (the first
    path cell in any case).  Returns xy [N, 2] (cell centres) and ok [N] (the
    robot's cell is on the field; False: xy is the robot's own position)."""
    n_env = pose.shape[0]
    xy = np.empty((n_env, 2), np.float64)
    ok = np.zeros(n_env, np.bool_)
    for n in prange(n_env):
        ox, oy = origin[n, 0], origin[n, 1]
        gx, gy = (pose[n, 0] - ox) / cell_m, (pose[n, 1] - oy) / cell_m
        r, c = int(math.floor(gy)), int(math.floor(gx))
        field = fields[n, goal[n]]
        xy[n, 0], xy[n, 1] = pose[n, 0], pose[n, 1]
        if not (0 <= r < h[n] and 0 <= c < w_[n]) or not field[r, c] < math.inf:
            continue
        ok[n] = True
        x, y = sight_carrot(field, trav, n, h[n], w_[n], gx, gy, lookahead_m / cell_m, 1.0)
        xy[n, 0], xy[n, 1] = ox + x * cell_m, oy + y * cell_m
    return xy, ok


def steer(error: np.ndarray, cfg: FollowerConfig = FollowerConfig()) -> np.ndarray:
    """[N] heading error (rad, CCW positive) -> [N, 2] normalised (v, w)."""
    error = np.asarray(error, np.float64)
    w = np.clip(cfg.k_angular * error, -1.0, 1.0)
    v = np.where(np.abs(error) > np.deg2rad(cfg.turn_deg), 0.0, cfg.speed * np.cos(error))
    return np.stack([v, w], -1)


class PathFollower:
    """Batched :func:`steer` plus stuck detection and recovery for N envs."""

    def __init__(self, num_envs: int, cfg: FollowerConfig, control_hz: float, max_angular_rps: float,
                 rng: np.random.Generator):
        self.cfg, self.rng = cfg, rng
        dt = 1.0 / control_hz
        self.window = max(1, round(cfg.stuck_s * control_hz))
        self.backup_steps = round(cfg.backup_s * control_hz)
        turn = math.radians(cfg.recover_turn_deg)
        self.turn_steps = max(1, math.ceil(turn / (max_angular_rps * dt)))
        self.turn_rate = turn / (self.turn_steps * max_angular_rps * dt)  # exactly recover_turn_deg in total
        self.keep_sign_steps = round(cfg.keep_sign_s * control_hz)
        n = num_envs
        self.xy = np.zeros((n, self.window + 1, 2))  # ring of past positions
        self.forward = np.zeros((n, self.window), bool)  # ring of "commanded forward"
        self.t = np.zeros(n, np.int64)  # steps since reset
        self.recover_left = np.zeros(n, np.int64)  # > 0: recovering (backup, then turn)
        self.sign = np.ones(n)
        self.last_recovery = np.full(n, -10**9)

    def reset(self, env_ids: np.ndarray, pose: np.ndarray) -> None:
        self.xy[env_ids] = pose[env_ids, None, :2]
        self.forward[env_ids] = False
        self.t[env_ids] = 0
        self.recover_left[env_ids] = 0
        self.last_recovery[env_ids] = -10**9

    def __call__(self, error: np.ndarray, pose: np.ndarray, active: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Actions [N, 2] for heading errors [N] at poses [N, 3] (zero where not
        ``active``), and bool [N]: a recovery ended this step (replan now)."""
        w, rows = self.window, np.arange(len(self.t))
        self.xy[rows, self.t % (w + 1)] = pose[:, :2]
        actions = np.where(active[:, None], steer(error, self.cfg), 0.0)
        # stuck: every command of the window was forward and the robot did not get anywhere
        oldest = self.xy[rows, (self.t + 1) % (w + 1)]
        moved = np.hypot(*(pose[:, :2] - oldest).T)
        stuck = active & (self.recover_left == 0) & (self.t >= w) & self.forward.all(1) & (moved < self.cfg.stuck_m)
        for e in np.flatnonzero(stuck):
            if self.t[e] - self.last_recovery[e] > self.keep_sign_steps:
                self.sign[e] = self.rng.choice((-1.0, 1.0))
            self.recover_left[e] = self.backup_steps + self.turn_steps
        rec = active & (self.recover_left > 0)
        backing = rec & (self.recover_left > self.turn_steps)
        actions[backing] = (-self.cfg.backup_speed, 0.0)
        turning = rec & ~backing
        actions[turning, 0] = 0.0
        actions[turning, 1] = self.sign[turning] * self.turn_rate
        self.recover_left[rec] -= 1
        ended = rec & (self.recover_left == 0)
        self.last_recovery[rec] = self.t[rec]
        self.forward[rows, self.t % w] = actions[:, 0] > _FORWARD
        self.t += 1
        return actions, ended
