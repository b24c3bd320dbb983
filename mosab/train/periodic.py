"""Periodic evaluation during training: a fixed small episode set on the
training scenes, prediction-only with deterministic actions (as the paper
selects its best checkpoint)."""
from __future__ import annotations

import time

from mosab.agents.learned import LearnedAgent
from mosab.task.episodes import episode_set


def evaluate_training_policy(trainer) -> dict:
    from mosab.eval.evaluate import run_episodes

    cfg, t = trainer.cfg, trainer.cfg.train
    if not hasattr(trainer, "_eval_task"):
        from mosab.task.core import build_task

        # The evaluations' batch (null: the training's), at most one env per episode; the world holds
        # only the episodes' scenes: a mix's largest plan would otherwise size every env's buffers.
        count, per_scene = int(t.eval_scenes), int(t.eval_episodes_per_scene)
        episodes = min(count, len(trainer.task.world.scenes)) * per_scene
        n = min(int(cfg.world.num_envs if cfg.eval.num_envs is None else cfg.eval.num_envs), episodes)
        trainer._eval_task = build_task(cfg, num_envs=n, seed=int(cfg.eval.seed), scene_count=count)
        trainer._eval_episodes = episode_set(trainer._eval_task.world.scenes, trainer._eval_task.task_cfg, per_scene,
                                             seed=int(cfg.eval.seed))
    agent = LearnedAgent(trainer.model, deterministic=True, bf16=trainer.bf16,
                         inputs=trainer.task.inputs)
    start = time.perf_counter()
    trainer.modules.eval()
    df = run_episodes(agent, trainer._eval_task, trainer._eval_episodes)
    trainer.modules.train()
    return {"eval_success": float(df["success"].mean()), "eval_spl": float(df["spl"].mean()),
            "eval_progress": float(df["progress"].mean()), "eval_episodes": int(len(df)),
            "time_eval_s": round(time.perf_counter() - start, 3)}  # what it adds to training's wall time
