"""`mosab bench adaptation checkpoint=<run|file>`: how much of a training curve is the
policy learning during its own episodes.

PPO updates the policy every ``train.rollout_steps`` steps, and with them the
prediction head, on the true directions of the episodes still running. So the
training-episode success of ``metrics.csv`` and ``episodes.csv`` measures a policy
that adapts to the apartments in flight. The shorter the rollout, the more updates
an episode spans (docs/experiments.md: 0.32 frozen against 0.69 live at 128 x 32).

This runs the checkpoint in the trainer twice from the same fresh episodes: every
env is reset under the run's curriculum, once with the weights frozen and once
training on as the trainer does. The first episode of every env is scored, split by
kind (ground-truth direction or own prediction). The frozen figures are what
``mosab eval`` measures; live minus frozen is the in-episode adaptation.
"""
from __future__ import annotations

import math
import tempfile
from pathlib import Path

import numpy as np
from omegaconf import open_dict

from mosab.agents.checkpoint_io import check_model, config, load, of


def first_episodes(run_cfg, st: dict, live: bool, keep_optimizer: bool) -> dict:
    """Success and kind of every env's first episode after a reset, with ``live`` updates in between
    (``keep_optimizer``: Adam's moments from the checkpoint, as the run would go on)."""
    from mosab.runinfo import seed_everything
    from mosab.train.ppo import Trainer

    seed_everything(int(run_cfg.seed))
    with tempfile.TemporaryDirectory() as tmp:
        tr = Trainer(run_cfg, Path(tmp))
        check_model(tr.modules, st)
        tr.modules.load_state_dict(st["model"])
        if keep_optimizer and "optim" in st:
            tr.optim.load_state_dict(st["optim"])
        if "curriculum" in st:
            tr.curriculum.load_state_dict(st["curriculum"])
        tr._td = None  # the first rollout resets every env
        n = tr.task.num_envs
        success, pred = np.full(n, np.nan), np.zeros(n, bool)
        limit = math.ceil(tr.task.task_cfg.max_steps / int(run_cfg.train.rollout_steps)) + 1  # the training episodes
        updates = 0
        for _ in range(limit):
            batch = tr.rollout()
            nxt = batch["next"]
            done = nxt["done"].squeeze(-1).numpy()
            for e in np.flatnonzero(np.isnan(success) & done.any(1)):
                t = int(np.argmax(done[e]))
                success[e] = float(nxt["success"][e, t].item())
                pred[e] = bool(nxt["pred_episode"][e, t].item())
            if not np.isnan(success).any():
                break
            if live:  # the same action noise as the frozen run: only the weights differ
                tr.learn(batch, keep_rng=True)
                updates += 1
    return {"success": success, "pred": pred, "updates": updates}


def measure(cfg) -> dict:
    """The JSON of ``mosab bench adaptation`` (a checkpoint is required when the job starts: mosab/guard.py)."""
    path = of(cfg)
    st = load(path)
    run_cfg = config(st, f"checkpoint {str(path)!r}")
    lr, head_weight = cfg.bench.adaptation.lr, cfg.bench.adaptation.head_weight
    keep_optimizer = lr is None or float(lr) == float(run_cfg.train.lr)  # its state holds the run's lr
    with open_dict(run_cfg):
        run_cfg.train.threads = int(cfg.train.threads)
        run_cfg.model.init = None  # the checkpoint's weights replace any start: no clone to find or make
        if lr is not None:
            run_cfg.train.lr = float(lr)
        if head_weight is not None and run_cfg.model.head.get("weight") is not None:
            run_cfg.model.head.weight = float(head_weight)
    out = {"what": "adaptation", "checkpoint": str(path), "num_envs": int(run_cfg.world.num_envs),
           "rollout_steps": int(run_cfg.train.rollout_steps), "lr": float(run_cfg.train.lr),
           "head_weight": run_cfg.model.head.get("weight")}
    for mode in ("frozen", "live"):
        r = first_episodes(run_cfg, st, live=mode == "live", keep_optimizer=keep_optimizer)
        s, p = r["success"], r["pred"]
        out[f"{mode}_success_pred"] = round(float(s[p].mean()), 4) if p.any() else float("nan")
        out[f"{mode}_success_gt"] = round(float(s[~p].mean()), 4) if (~p).any() else float("nan")
        out["episodes_pred"], out["episodes_gt"] = int(p.sum()), int((~p).sum())
        if mode == "live":
            out["updates"] = r["updates"]
    out["gain_pred"] = round(out["live_success_pred"] - out["frozen_success_pred"], 4)
    return out
