"""Full PPO updates of mosab's trainer as ``mosab train`` runs them, timed: what both
``mosab bench train`` (:mod:`mosab.bench`) and ``mosab bench sb3``
(:mod:`mosab.bench_sb3`) measure, kept here so that neither imports the other's module."""
from __future__ import annotations

import time


def fresh_batch(trainer):
    """A new rollout with its advantages, the modules back in training mode: what
    ``mosab train`` hands to the update."""
    trainer.modules.eval()
    batch = trainer.collect()
    trainer.advantages(batch)
    trainer.modules.train()
    return batch


def train_update(trainer) -> float:
    """One full PPO update as ``mosab train`` runs it (collect, advantages, update);
    returns the seconds in the update phase."""
    batch = fresh_batch(trainer)
    t0 = time.perf_counter()
    trainer.update(batch)
    return time.perf_counter() - t0


def time_train_updates(trainer, updates: int) -> tuple[float, float]:
    """(wall seconds, seconds in the update phase) of ``updates`` full updates; the
    trainer's env and forward timers count from zero over the same window."""
    trainer.timers.update(forward=0.0, env=0.0)
    t_update, t0 = 0.0, time.perf_counter()
    for _ in range(updates):
        t_update += train_update(trainer)
    return time.perf_counter() - t0, t_update
