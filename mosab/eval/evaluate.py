"""`mosab eval`: an agent on a fixed, seeded episode set, batched over the task's envs.

``mosab eval agent=sgolam|oracle|random`` or ``mosab eval checkpoint=<run|file|name>``
(a name: a shipped agent of ``checkpoints/``; the checkpoint brings its own crops and model),
with the same scene overrides as training (``scenes.split=test``,
``scenes=igibson scenes.split=train``, ...).  Every agent meets the same
(scene, start pose, targets) list (:func:`mosab.task.episodes.episode_set`
seeded by ``eval.seed``), so comparisons are paired.  Writes
``episodes.csv`` (one row per episode) and ``summary.json`` into the run
folder, prints the per-k table of the split and the per-scene table, and ends
stdout with the summary as one JSON line (without its ``per_scene`` block).

Learned agents run prediction-only with deterministic actions
(``eval.stochastic=true`` samples).  The paper's real-robot deployment knobs
are neutral by default in simulation: ``eval.action_scale`` (paper 0.55)
multiplies every agent's actions here; ``eval.temperature`` (0.1) and
``eval.inflate_m`` (0.05) are the learned agent's (its prediction softmax and
the obstacles of the map it sees).

:func:`run_episodes` is the reusable part (the trainer's periodic evaluation
calls it with its own agent and task).
"""
from __future__ import annotations

import json
import time
from pathlib import Path
from typing import Sequence

import numpy as np
import pandas as pd

from mosab import io
from mosab.eval import figures as fig
from mosab.eval.metrics import OUTCOMES, classify_outcomes, episode_metrics, format_scenes, format_table, summarize
from mosab.task.episodes import Episode

#: :func:`run_episodes`' ``stuck_window_s`` / ``stuck_m`` where a caller gives none (a job: ``eval.*``)
STUCK_WINDOW_S, STUCK_M = 10.0, 0.3


class _Run:
    """One evaluation in progress: which episode each env slot runs, its leg
    distances come from the task (for PPL's L*(F)); when each target was found, the path length at
    the last find, the positions of the last ``stuck_window_s`` (a ring per env, for the outcome)
    and the rows of the episodes that ended."""

    def __init__(self, agent, task, episodes: Sequence[Episode], figure_set: set, video: bool,
                 out_dir: Path | None, split: str, stuck_window_s: float = STUCK_WINDOW_S,
                 stuck_m: float = STUCK_M):
        n, g = task.num_envs, task.world.config.max_goals
        self.agent, self.task, self.episodes, self.split = agent, task, episodes, split
        self.figure_set, self.video, self.out_dir = figure_set, video, out_dir
        self.pending = iter(enumerate(episodes))
        self.episode = np.full(n, -1, np.int64)  # index into the episode list; -1 = idle
        self.found_step = np.full((n, g), -1, np.int64)
        self.path_last_find = np.zeros(n)
        self.t0 = np.zeros(n)
        self.videos: dict[int, fig.EpisodeVideo] = {}
        self.rows: list[dict] = []
        # positions after steps t-W..t in slots t % (W+1): the oldest is the one W steps back
        self.window = max(1, round(stuck_window_s * task.world.config.robot.control_hz))
        self.xy = np.zeros((n, self.window + 1, 2))
        self.actions = np.zeros((n, self.window + 1, 2))  # the commands that led there (how a robot stalls)
        self.collisions = np.zeros((n, self.window + 1), np.int64)  # running collision counts
        # sums of exp(i angle) of the predicted (arg-max) and the labelled direction in the world frame:
        # a prediction that turns with the robot spreads where the label it should name holds still
        self.pred_dir = np.zeros(n, np.complex128)
        self.label_dir = np.zeros(n, np.complex128)
        self.n_dir = np.zeros(n, np.int64)
        self.stuck_m = stuck_m

    def deal(self, env_ids: np.ndarray) -> None:
        """Start the next pending episodes in these slots (idle when none is left)."""
        task = self.task
        self.episode[env_ids] = -1
        starts = [(int(e), *nxt) for e, nxt in zip(env_ids, self.pending)]
        if not starts:
            return
        ids = np.array([s[0] for s in starts])
        task.reset(ids, [s[2] for s in starts])
        self.xy[ids] = task.world.pose[ids, None, :2]  # an episode shorter than the window counts from its start
        self.collisions[ids] = 0
        self.pred_dir[ids], self.label_dir[ids], self.n_dir[ids] = 0.0, 0.0, 0
        for e, i, ep in starts:
            self.episode[e] = i
            self.found_step[e] = -1
            self.path_last_find[e] = 0.0
            self.t0[e] = time.perf_counter()
            if i in self.figure_set and self.video:
                self.videos[e] = fig.EpisodeVideo(self.out_dir / "figures" / f"episode-{i:04d}.mp4")
        self.agent.reset(task, ids)

    def step(self, action_scale: float) -> np.ndarray:
        """One step of every env; returns the slots whose episode ended."""
        task = self.task
        obs = task.observe() if self.agent.needs_observation else None
        actions, prediction = self.agent.act(task, obs)
        if prediction is not None:  # the world direction each names, at the pose it was made at
            yaw = task.world.pose[:, 2]
            self.pred_dir += np.exp(1j * (yaw + np.argmax(prediction, 1) * (2 * np.pi / task.num_bins)))
            self.label_dir += np.exp(1j * (yaw + task.labels["waypoint_angle"]))
            self.n_dir += 1
        actions = np.asarray(actions, np.float64) * action_scale
        actions[self.episode < 0] = 0.0
        wanted_before = task.wanted.copy()
        _, terminated, truncated, found_now = task.step(actions, prediction)
        slot = (np.arange(task.num_envs), task.steps % (self.window + 1))
        self.xy[slot] = task.world.pose[:, :2]
        self.actions[slot] = actions
        self.collisions[slot] = task.world.collision_count
        hit = found_now > 0
        self.path_last_find[hit] = task.world.path_length[hit]
        env_hit, goal_hit = np.nonzero(wanted_before & ~task.wanted)
        self.found_step[env_hit, goal_hit] = task.steps[env_hit]
        for e, v in self.videos.items():
            v.add(task, e)
        done = np.flatnonzero((self.episode >= 0) & (terminated | truncated))
        for e in done:
            self.finish(int(e), bool(terminated[e]), bool(truncated[e]))
        return done

    def displacement(self, e: int) -> float:
        """How far slot e's robot got over the last window (straight line, metres)."""
        t, slots = int(self.task.steps[e]), self.window + 1
        return float(np.hypot(*(self.xy[e, t % slots] - self.xy[e, (t + 1) % slots])))

    def window_behaviour(self, e: int) -> dict:
        """Slot e's mean linear command, mean |angular| command and collisions over the
        last window (or the episode, if shorter): a stuck robot that presses into a wall
        collides; one that stalls in open space commands v ~ 0."""
        t, slots = int(self.task.steps[e]), self.window + 1
        n = max(1, min(t, self.window))
        last = (t - np.arange(n)) % slots
        a = self.actions[e, last]
        return {"window_v": round(float(a[:, 0].mean()), 4), "window_w_abs": round(float(np.abs(a[:, 1]).mean()), 4),
                "window_collisions": int(self.collisions[e, t % slots] - self.collisions[e, (t - n) % slots])
                if t > self.window else int(self.collisions[e, t % slots])}

    def direction_spread(self, e: int) -> dict:
        """Circular variance (0: one direction, 1: no preferred one) over slot e's episode of
        the world direction its predictions named and of the one its labels named (NaN without
        predictions): a head whose guess turns with the robot spreads far more than its label."""
        n = int(self.n_dir[e])
        if n == 0:
            return {"pred_world_circvar": float("nan"), "label_world_circvar": float("nan")}
        return {"pred_world_circvar": round(1 - abs(self.pred_dir[e]) / n, 4),
                "label_world_circvar": round(1 - abs(self.label_dir[e]) / n, 4)}

    def finish(self, e: int, terminated: bool, truncated: bool) -> None:
        """Record the row of slot e's episode (and its figure) before the slot is reused."""
        task, w = self.task, self.task.world
        i = int(self.episode[e])
        ep = self.episodes[i]
        scene = w.scenes[ep.scene_index].name
        d0, D = task.legs[e]
        found_step = self.found_step[e, : ep.k]
        m = episode_metrics(d0, D, found_step >= 0, float(w.path_length[e]), float(self.path_last_find[e]))
        end = "success" if m["success"] else ("collisions" if terminated else "steps")
        disp = self.displacement(e)
        collision_limit = terminated and int(w.collision_count[e]) > task.task_cfg.max_collisions
        outcome = classify_outcomes([m["success"] == 1], [collision_limit], [truncated], [disp], self.stuck_m)[0]
        self.rows.append({"episode": i, "scene": scene, "split": self.split, "k": ep.k, **m,
                          "steps": int(task.steps[e]), "collisions": int(w.collision_count[e]),
                          "path_length": float(w.path_length[e]), "path_last_find": float(self.path_last_find[e]),
                          "end": end, "outcome": outcome, "window_disp_m": round(disp, 4), **self.window_behaviour(e),
                          # targets the map ever showed, and those of them still wanted: a failure with
                          # none left on the map is a search that did not reach them, else a failure to get there
                          "targets_seen": int(task.map.seen[e, : ep.k].sum()),
                          "seen_unfound": int((task.wanted[e, : ep.k] & task.map.seen[e, : ep.k]).sum()),
                          **self.direction_spread(e),
                          "time_s": time.perf_counter() - self.t0[e]})
        if i in self.figure_set:
            title = f"{scene} ep {i}: {m['num_found']}/{ep.k} found, SPL {m['spl']:.2f}, {int(task.steps[e])} steps"
            io.write_png(self.out_dir / "figures" / f"episode-{i:04d}.png",
                         fig.episode_figure(task, e, ep.start, found_step, title))
        if e in self.videos:
            self.videos.pop(e).close()


def run_episodes(agent, task, episodes: Sequence[Episode], *, action_scale: float = 1.0,
                 figure_episodes: Sequence[int] = (), out_dir: Path | None = None, video: bool = False,
                 split: str = "", progress: str = "false", label: str = "", stuck_window_s: float = STUCK_WINDOW_S,
                 stuck_m: float = STUCK_M) -> pd.DataFrame:
    """Run ``agent`` on every episode of ``episodes`` and return one row per
    episode (in list order).

    Episodes are dealt to free env slots in order; when one ends (all found,
    too many collisions or the step limit), its row is recorded and the next
    episode starts in that slot.  Slots with nothing left step with zero action
    and are ignored.  The state's direction slot always carries the agent's
    own prediction (``task.pred_episode``, whatever the task's curriculum
    ``episode_mode`` says; it is restored afterwards), never the ground truth.
    ``action_scale`` multiplies every action (a deployment knob).
    ``figure_episodes``: indices whose final map (and with ``video`` an mp4)
    go to ``out_dir/figures``.  ``progress``: auto | true | false (a bar on stderr).
    ``outcome`` (:func:`mosab.eval.metrics.classify_outcomes`): a step-limit end
    is ``stuck`` when the robot moved less than ``stuck_m`` over the last
    ``stuck_window_s`` seconds (``window_disp_m``)."""
    from mosab.progress import Progress

    if not episodes:
        return pd.DataFrame()
    figure_set = {int(i) for i in figure_episodes} if out_dir is not None else set()
    run = _Run(agent, task, episodes, figure_set, video, out_dir, split, stuck_window_s, stuck_m)
    mode, task.episode_mode = task.episode_mode, lambda count: np.ones(count, bool)
    task.pred_episode[:] = True
    bar = Progress(len(episodes), progress, label=label, unit="episodes/s")
    try:
        run.deal(np.arange(task.num_envs))
        while (run.episode >= 0).any():
            done = run.step(action_scale)
            if len(done):
                run.deal(done)
                bar.update(len(run.rows))
    finally:
        task.episode_mode = mode
        bar.close()
    return pd.DataFrame(run.rows).sort_values("episode", kind="stable").reset_index(drop=True)


def evaluate(cfg, out_dir: Path, quiet: bool = False, label: str = "") -> dict:
    """Evaluate the agent of ``cfg`` (``agent=`` or ``checkpoint=``) on its fixed
    episode set; writes ``out_dir/episodes.csv`` and ``summary.json`` and returns the summary."""
    from mosab.agents.base import check_choice, make_agent
    from mosab.task.core import build_task
    from mosab.task.episodes import episode_set

    from mosab.runinfo import set_threads

    check_choice(cfg)
    if cfg.get("agent") is None and cfg.checkpoint not in (None, ""):
        from mosab.agents.learned import with_checkpoint_settings

        cfg = with_checkpoint_settings(cfg)  # its own crops, model and label: no preset needed
    ev = cfg.eval  # its values were checked when the job started (mosab/guard.py)
    set_threads(int(cfg.train.threads))  # as training: parallel evaluations must not oversubscribe the cores
    task = build_task(cfg, num_envs=None if ev.num_envs is None else int(ev.num_envs),
                      scene_count=None if ev.num_scenes is None else int(ev.num_scenes))
    agent = make_agent(cfg, task)
    learned = cfg.get("agent") is None  # no agent node: the checkpoint's
    name = f"checkpoint:{cfg.checkpoint}" if learned else cfg.agent.name
    split = str(cfg.scenes.split)
    episodes = episode_set(task.world.scenes, task.task_cfg, int(ev.episodes_per_scene), int(ev.seed),
                           None if ev.k is None else int(ev.k))
    figures = int(ev.figures)
    chosen = np.unique(np.linspace(0, len(episodes) - 1, figures).round().astype(int)) if figures else []
    t0 = time.perf_counter()
    df = run_episodes(agent, task, episodes, action_scale=float(ev.action_scale), figure_episodes=chosen,
                      out_dir=out_dir, video=bool(ev.video), split=split, label=label,
                      progress=str(cfg.train.progress), stuck_window_s=float(ev.stuck_window_s),
                      stuck_m=float(ev.stuck_m))
    wall = time.perf_counter() - t0
    summary = {"agent": name, "source": str(cfg.scenes.source), "split": split, **summarize(df),
               "wall_s": round(wall, 2), "episodes_per_s": round(len(df) / wall, 3),
               "env_steps_per_s": round(float(df["steps"].sum()) / wall, 1), "num_envs": task.num_envs,
               "stochastic": bool(ev.stochastic) and learned,
               "ground_truth_direction": bool(ev.ground_truth_direction) and learned}
    io.atomic_write(Path(out_dir) / "episodes.csv", lambda p: df.to_csv(p, index=False))
    io.write_json(Path(out_dir) / "summary.json", summary)
    if not quiet:
        print(format_table(df, f"{name} on {summary['source']} {split}: {len(df)} episodes (percent)"))
        print()
        print(format_scenes(df))
        print("outcomes (percent): " + ", ".join(f"{o} {100 * summary['outcome_frac'][o]:.1f}" for o in OUTCOMES))
        print(f"\n{len(df)} episodes in {wall:.1f} s: {summary['episodes_per_s']:.2f} episodes/s, "
              f"{summary['env_steps_per_s']:.0f} env-steps/s on {task.num_envs} envs -> {out_dir}")
    return summary


def run(cfg, run_dir: Path) -> dict:
    """The `mosab eval` job: episodes.csv, summary.json, tables, the JSON line."""
    summary = evaluate(cfg, run_dir)
    print(json.dumps({k: v for k, v in summary.items() if k != "per_scene"}, sort_keys=True))
    return summary
