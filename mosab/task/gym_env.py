"""The task as a single-episode gymnasium environment, ``mosab/MultiObjectSearch-v0``.

Observation: a Dict of ``coarse_map``/``fine_map`` (uint8, channel-first) and
``state`` (float32); the labels and episode statistics are in ``info``.  The
action is a Box in [-1, 1]^2.  A predicted waypoint distribution can be passed
with :meth:`MultiObjectSearchGym.set_prediction` before :meth:`step` (agents
without a prediction head, e.g. Stable-Baselines3's PPO, simply don't).
"""
from __future__ import annotations

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from mosab import GYM_ENV_ID as ENV_ID  # registered by `import mosab` (mosab/__init__.py)
from mosab.sim.world import WorldConfig
from mosab.task.config import TaskConfig
from mosab.task.core import ObsConfig, SearchTask
from mosab.task.state import state_dim_of


class MultiObjectSearchGym(gym.Env):
    """One multi-object search episode at a time (num_envs = 1 of the batched task)."""

    metadata = {"render_modes": ["rgb_array"], "render_fps": 10}

    def __init__(self, scenes=None, task: TaskConfig | None = None, world: WorldConfig | None = None,
                 obs: ObsConfig | None = None, render_mode: str | None = None):
        if scenes is None:
            from mosab.sim.sources import ProceduralSource
            scenes = ProceduralSource("train", num_scenes=16)
        world = WorldConfig(**{**(world or WorldConfig()).__dict__, "num_envs": 1})
        self._args = (scenes, task or TaskConfig(), world, obs or ObsConfig())
        self.task = SearchTask(*self._args, seed=0)
        o = self.task.observe()
        img = lambda a: spaces.Box(0, 255, shape=a.shape[1:], dtype=np.uint8)
        self.observation_space = spaces.Dict({
            "coarse_map": img(o["coarse_map"]), "fine_map": img(o["fine_map"]),
            "state": spaces.Box(*self._state_bounds(), dtype=np.float32)})
        self.action_space = spaces.Box(-1.0, 1.0, shape=(2,), dtype=np.float32)
        self.render_mode = render_mode
        self._prediction: np.ndarray | None = None

    def _state_bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """Per-slot bounds: probabilities and flags in [0, 1], the action in [-1, 1], and
        the pose variance at most (span / 2)² for the span driven in H steps."""
        s, t = self.task.slots, self.task
        low = np.zeros(state_dim_of(s), np.float32)
        high = np.ones(state_dim_of(s), np.float32)
        low[s["prev_action"]] = -1.0
        robot = t.world.config.robot
        span = t.task_cfg.history * robot.max_linear_mps / robot.control_hz
        high[s["pose_var"]] = (span / 2) ** 2 + 1e-6
        return low, high

    def set_prediction(self, prediction: np.ndarray) -> None:
        """The agent's predicted distribution [B] for the observation it acts on next."""
        self._prediction = np.asarray(prediction, np.float32).reshape(1, -1)

    def _obs_info(self):
        o = self.task.observe()
        obs = {k: o[k][0] for k in ("coarse_map", "fine_map", "state")}
        info = {k: o[k][0] for k in ("goal", *self.task.labels)}
        info.update({k: v[0] for k, v in self.task.info().items()})
        return obs, info

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        if seed is not None:
            self.task.seed(seed)
        self.task.reset(np.array([0]))
        self._prediction = None
        return self._obs_info()

    def step(self, action):
        reward, terminated, truncated, _ = self.task.step(np.asarray(action, np.float64).reshape(1, 2),
                                                          self._prediction)
        self._prediction = None
        obs, info = self._obs_info()
        return obs, float(reward[0]), bool(terminated[0]), bool(truncated[0]), info

    def render(self):
        if self.render_mode == "rgb_array":
            return np.ascontiguousarray(self.task.map.rgb(self.task.world, 0)[::-1])
        return None
