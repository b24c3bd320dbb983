"""Full PPO iterations of mosab's trainer as ``mosab train`` runs them, timed: what both
``mosab bench train`` (:mod:`mosab.bench`) and ``mosab bench sb3``
(:mod:`mosab.bench_sb3`) measure, kept here so that neither imports the other's module."""
from __future__ import annotations

import time

from omegaconf import OmegaConf


def train_update(trainer) -> float:
    """One training iteration as ``mosab train`` runs it (:meth:`mosab.train.ppo.Trainer.iterate`:
    collect, advantages, update); returns the seconds of its learning phase (advantages and update)."""
    return trainer.iterate()[3]


def time_train_updates(trainer, updates: int) -> tuple[float, float]:
    """(wall seconds, seconds in the learning phase) of ``updates`` full iterations; the
    trainer's env and forward timers count from zero over the same window."""
    trainer.timers.update(forward=0.0, env=0.0)
    t_update, t0 = 0.0, time.perf_counter()
    for _ in range(updates):
        t_update += train_update(trainer)
    return time.perf_counter() - t0, t_update


def ppo_alone(cfg):
    """``cfg`` with fresh weights (model.init=null): a benchmark of training times its PPO; the
    pre-training stage is timed apart (``mosab pretrain``), and the weights do not change what an
    update costs."""
    cfg = OmegaConf.create(OmegaConf.to_container(cfg, resolve=True))
    cfg.model.init = None
    return cfg
