"""Curricula, registered as ``curriculum``: per episode, does the policy see the
ground-truth direction or its own prediction?  Their parameters are checked when
a job starts (mosab/guard.py).

A curriculum draws the episode kind at reset (``draw``) and learns from finished
episodes (``update``); its state is part of a checkpoint.
"""
from __future__ import annotations

from collections import deque

import numpy as np

from mosab.registry import register


class Curriculum:
    def __init__(self, seed: int = 0):
        self.rng = np.random.default_rng(np.random.SeedSequence([seed, 7]))
        self.env_steps = 0

    def probability(self) -> float:
        raise NotImplementedError

    def draw(self, count: int) -> np.ndarray:
        """[count] bool: True = a prediction episode."""
        return self.rng.random(count) < self.probability()

    def update(self, success: np.ndarray, pred_episode: np.ndarray) -> None:
        """Outcomes of the episodes that just ended."""

    def state_dict(self) -> dict:
        return {"rng": self.rng.bit_generator.state, "env_steps": self.env_steps}

    def load_state_dict(self, state: dict) -> None:
        self.rng.bit_generator.state = state["rng"]
        self.env_steps = state["env_steps"]


@register("curriculum", "paper")
class PaperCurriculum(Curriculum):
    """Start at p=0.16; while success over the last 32 episodes > 50%, +0.02 every 4 episodes, up to 0.72."""

    def __init__(self, start: float = 0.16, step: float = 0.02, every: int = 4, threshold: float = 0.5,
                 window: int = 32, cap: float = 0.72, gate: str = "all", seed: int = 0, **_):
        super().__init__(seed)
        self.p, self.step, self.every, self.threshold, self.cap, self.gate = start, step, every, threshold, cap, gate
        self.window = deque(maxlen=window)
        self.since = 0  # episodes since the last raise

    def probability(self) -> float:
        return self.p

    def update(self, success, pred_episode) -> None:
        for s, pred in zip(np.asarray(success, bool), np.asarray(pred_episode, bool)):
            if self.gate == "all" or not pred:  # gate "gt": prediction episodes do not hold p back
                self.window.append(bool(s))
            self.since += 1
            full = len(self.window) == self.window.maxlen
            if full and np.mean(self.window) > self.threshold and self.since >= self.every:
                self.p = min(self.cap, self.p + self.step)
                self.since = 0

    def state_dict(self) -> dict:
        return {**super().state_dict(), "p": self.p, "window": list(self.window), "since": self.since}

    def load_state_dict(self, state: dict) -> None:
        super().load_state_dict(state)
        self.p, self.since = state["p"], state["since"]
        self.window.clear()
        self.window.extend(state["window"])


@register("curriculum", "constant")
class ConstantCurriculum(Curriculum):
    """A fixed probability p of a prediction episode."""

    def __init__(self, p: float = 0.5, seed: int = 0, **_):
        super().__init__(seed)
        self.p = p

    def probability(self) -> float:
        return self.p


@register("curriculum", "gt_only")
class GroundTruthOnly(ConstantCurriculum):
    """Always the ground-truth direction (no curriculum)."""

    def __init__(self, seed: int = 0, **_):
        super().__init__(0.0, seed)


@register("curriculum", "pred_only")
class PredictionOnly(ConstantCurriculum):
    """Always the agent's own prediction (no curriculum)."""

    def __init__(self, seed: int = 0, **_):
        super().__init__(1.0, seed)


@register("curriculum", "linear")
class LinearCurriculum(Curriculum):
    """p rises linearly from ``start`` to ``end`` over ``steps`` env steps."""

    def __init__(self, start: float = 0.16, end: float = 0.72, steps: int = 2_000_000, seed: int = 0, **_):
        super().__init__(seed)
        self.start, self.end, self.steps = start, end, max(int(steps), 1)

    def probability(self) -> float:
        return self.start + (self.end - self.start) * min(1.0, self.env_steps / self.steps)
