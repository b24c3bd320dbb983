"""The multi-object search task for N envs, stepped as arrays.

One :class:`SearchTask` owns a :class:`~mosab.sim.world.World`, a
:class:`~mosab.mapping.semantic_map.SemanticMap` and the task logic: episode
sampling, the found rule, rewards, episode ends, the robot-state vector and the
labels.  The torchrl and gymnasium environments are thin adapters over it.

Per step: move, scan, integrate the map, find targets (seen and near), reward,
update histories, end episodes, then compute the labels and the observation at
the new pose (labels are never one step late).
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable, Sequence

import numpy as np

from mosab.errors import ConfigError
from mosab.mapping.crops import egocentric_crops
from mosab.mapping.frontier import target_path_closeness
from mosab.mapping.palette import Palette
from mosab.mapping.semantic_map import SemanticMap
from mosab.sim import geodesic
from mosab.sim.geodesic import angle_bin
from mosab.sim.sources import sample_scene_indices
from mosab.sim.world import World, WorldConfig
from mosab.task.config import TaskConfig
from mosab.task.episodes import Episode, sample_episode
from mosab.task.state import StateHistory, slots, state_dim_of


@dataclass(frozen=True)
class ObsConfig:
    """Egocentric crops (paper: coarse 224 px at 6.6 cm = 14.784 m, fine 84 px at
    3.3 cm = 2.772 m; whole cells per pixel keep the crops fast)."""

    coarse_px: int = 224
    coarse_m: float = 14.784
    fine_px: int = 84
    fine_m: float = 2.772
    trace_radius_m: float = 0.065
    palette: dict = field(default_factory=dict)


@dataclass(frozen=True)
class StateInputs:
    """What the agent's state vector holds beyond the paper's slots: choices of the model (its
    ``model`` config), so a checkpoint brings them to every task it acts in."""

    #: the state vector ends in the target slot (model.target_hint): per direction bin, how close
    #: a still-wanted target on the map comes along the coarse crop's free space
    target_hint: bool = False

    @classmethod
    def of(cls, model_cfg) -> StateInputs:
        """The choices of a ``model`` config (a mapping)."""
        return cls(bool(model_cfg["target_hint"]))

    def slots(self, num_bins: int, history: int, num_categories: int) -> dict[str, slice]:
        """The state vector's layout with these inputs (:mod:`mosab.task.state`)."""
        return slots(num_bins, history, num_categories, self.target_hint)


class SearchTask:
    """N multi-object search episodes in a pool of scenes."""

    def __init__(self, scenes: Sequence, task: TaskConfig = TaskConfig(), world: WorldConfig = WorldConfig(),
                 obs: ObsConfig = ObsConfig(), seed: int = 0):
        if world.max_goals < task.num_categories:
            world = WorldConfig(**{**world.__dict__, "max_goals": task.num_categories})
        self.task_cfg, self.obs_cfg = task, obs
        self.world = World(scenes, world, seed=seed)
        self.seed(seed)
        self.palette = Palette.from_dict(obs.palette)
        self.map = SemanticMap(self.world, obs.trace_radius_m, self.palette)
        n, g = world.num_envs, world.max_goals
        self.num_envs, self.num_bins = n, world.geodesic.num_bins
        self.history = StateHistory(n, self.num_bins, task.history)
        self.category = np.full((n, g), -1, np.int64)  # per goal slot; -1 = empty
        self.wanted = np.zeros((n, g), bool)
        self.k = np.zeros(n, np.int64)
        self.steps = np.zeros(n, np.int64)
        self.num_found = np.zeros(n, np.int64)
        self.dist = np.zeros((n, g), np.float64)  # geodesic robot -> each goal, this step
        self.ref_optimal = np.zeros(n)  # shortest open tour through all targets (SPL)
        self.ref_greedy = np.zeros(n)  # nearest-first tour (SPL_greedy)
        #: per env, geodesic legs of its episode: d0 [k] start -> target, D [k, k] target -> target
        self.legs: list[tuple[np.ndarray, np.ndarray] | None] = [None] * n
        self.pred_episode = np.zeros(n, bool)  # True: the direction input is the agent's own prediction
        self.inputs = StateInputs()  # the acting model's choices (a trainer or an agent sets them)
        #: called at every reset with the number of new episodes -> their kinds (the curriculum)
        self.episode_mode: Callable[[int], np.ndarray] | None = None
        self.prev_action = np.zeros((n, 2), np.float32)
        self.collided = np.zeros(n, bool)
        self.episodes: list[Episode | None] = [None] * n
        self.labels = {k: np.zeros(n, t) for k, t in (("waypoint_bin", np.int64), ("waypoint_angle", np.float32),
                                                     ("goal_angle", np.float32), ("goal_dist", np.float32),
                                                     ("goal_bin", np.int64), ("target_seen", bool))}
        self._prediction: np.ndarray | None = None
        self.reset(np.arange(n))

    def seed(self, seed: int | None) -> None:
        """Reseed episode sampling (task) and the world's own draws from one seed."""
        self.rng = np.random.default_rng(np.random.SeedSequence([0 if seed is None else seed, 1]))
        self.world.rng = np.random.default_rng(np.random.SeedSequence([0 if seed is None else seed, 0]))

    # -- episodes -------------------------------------------------------------
    def reset(self, env_ids: np.ndarray, episodes: Sequence[Episode] | None = None) -> None:
        """Start new episodes in ``env_ids``: sampled, or the given specs (evaluation)."""
        env_ids = np.asarray(env_ids, np.int64)
        if len(env_ids) == 0:
            return
        w = self.world
        if episodes is None:
            scene_idx = sample_scene_indices(w.scenes, self.rng, len(env_ids))
            episodes = [sample_episode(w.scenes[int(s)], int(s), self.task_cfg, self.rng) for s in scene_idx]
        w.load_scenes(env_ids, np.array([ep.scene_index for ep in episodes]))
        self.map.sync(w)
        self.map.reset(env_ids)
        for e, ep in zip(env_ids, episodes):
            self._start(int(e), ep)
        w.reset_poses(env_ids, np.array([ep.start for ep in episodes]))
        self.history.reset(env_ids, w.pose[env_ids, :2])
        if self._prediction is not None:  # a new episode's first crops draw no prediction, as a fresh task's do
            self._prediction[env_ids] = 0.0
        if self.episode_mode is not None:
            self.pred_episode[env_ids] = self.episode_mode(len(env_ids))
        self.steps[env_ids] = 0
        self.num_found[env_ids] = 0
        self.prev_action[env_ids] = 0.0
        self.collided[env_ids] = False
        self.dist[env_ids] = w.goal_distances()[env_ids]
        self._update_labels()

    def _start(self, e: int, ep: Episode) -> None:
        w = self.world
        xy = np.array(list(ep.targets) + [(x, y) for _, x, y in ep.distractors]).reshape(-1, 2)
        w.set_goals(e, xy)
        cats = list(ep.categories) + [c for c, _, _ in ep.distractors]
        self.category[e] = -1
        self.category[e, : len(cats)] = cats
        self.wanted[e] = False
        self.wanted[e, : ep.k] = True
        self.k[e] = ep.k
        self.episodes[e] = ep
        self._set_legs(e, ep)

    def _set_legs(self, e: int, ep: Episode) -> None:
        """The episode's geodesic legs and reference tours (from the world's goal fields)."""
        w = self.world
        d0, D = geodesic.leg_distances(w.fields[e, : ep.k, : w.h[e], : w.w[e]], ep.start[:2], np.array(ep.targets),
                                       w.config.cell_m, tuple(w.origin[e]))
        self.legs[e] = (d0, D)
        self.ref_optimal[e] = geodesic.shortest_tour(d0, D)[0]
        self.ref_greedy[e] = geodesic.greedy_tour(d0, D)[0]

    # -- state (checkpoints) ------------------------------------------------------
    #: per-env arrays that change while stepping (the rest is derived on load)
    _STATE = ("wanted", "steps", "num_found", "pred_episode", "prev_action", "collided")

    def state_dict(self) -> dict:
        """The exact state of every env as numpy arrays and plain values: world, map,
        state history, episode specs and counters, and the episode RNG.  Geodesic
        fields, leg distances, labels and pooled map levels are not stored but
        recomputed on load from the scenes and the goals."""
        return {"world": self.world.state_dict(), "map": self.map.state_dict(), "history": self.history.state_dict(),
                "episodes": [None if ep is None else _episode_dict(ep) for ep in self.episodes],
                **{k: getattr(self, k).copy() for k in self._STATE},
                "prediction": self._prediction, "rng": self.rng.bit_generator.state}

    def load_state_dict(self, st: dict) -> None:
        """Continue exactly where :meth:`state_dict` was taken (a task built from the same config)."""
        if len(st["episodes"]) != self.num_envs:
            raise ValueError(f"task state holds {len(st['episodes'])} envs, this task has {self.num_envs}")
        w = self.world
        w.load_state_dict(st["world"])
        self.map.load_state_dict(st["map"])
        self.map.sync(w)
        self.history.load_state_dict(st["history"])
        for e, spec in enumerate(st["episodes"]):
            ep = None if spec is None else Episode(**spec)
            self.episodes[e] = ep
            self.category[e] = -1
            if ep is not None:
                cats = list(ep.categories) + [c for c, _, _ in ep.distractors]
                self.category[e, : len(cats)] = cats
                self.k[e] = ep.k
                self._set_legs(e, ep)
        self.dist = w.goal_distances().astype(np.float64)  # as the last step or reset left them
        for k in self._STATE:
            if k in st:
                getattr(self, k)[:] = st[k]
        pred = st.get("prediction")
        self._prediction = None if pred is None else np.array(pred, np.float32)  # its own: reset zeroes rows
        self.rng.bit_generator.state = st["rng"]
        self._update_labels()

    # -- stepping ---------------------------------------------------------------
    def step(self, actions: np.ndarray, prediction: np.ndarray | None = None):
        """One control step for every env.  ``prediction`` [N, B]: the agent's
        predicted waypoint distribution for the observation it acted on (drawn in
        the next crops, kept in the history, fed back in prediction episodes).

        Returns (reward [N], terminated [N], truncated [N], found_now [N] count)."""
        c, w = self.task_cfg, self.world
        actions = np.clip(np.asarray(actions, np.float64).reshape(self.num_envs, 2), -1, 1)
        self.collided = w.step(actions).copy()
        scan = w.scan()
        self.map.integrate(w, scan, self.category, self.wanted)
        self.steps += 1
        # found: seen (its cells are in the map) and near, several per step possible
        dist = w.goal_distances().astype(np.float64)
        near = dist if c.found_metric == "geodesic" else np.hypot(*(w.goal_xy - w.pose[:, None, :2]).transpose(2, 0, 1))
        found = self.wanted & self.map.seen & (near < c.found_dist_m)
        if found.any():
            self.wanted &= ~found
            rows, goals = np.nonzero(found)
            self.map.mark_found(w, rows, goals)
        found_now = found.sum(1)
        self.num_found += found_now
        # potential on the closest *remaining* target, before and after: no jump on a switch or a find
        d_prev = self._closest_remaining()  # the last step's distances, the remaining set after this step's finds
        self.dist = dist
        d_now = self._closest_remaining()
        both = np.isfinite(d_prev) & np.isfinite(d_now)
        progress = np.subtract(d_prev, d_now, out=np.zeros(self.num_envs), where=both)
        reward = (c.reward_found * found_now + c.reward_time + c.reward_distance_weight * progress
                  + c.reward_collision * self.collided)
        self.history.push(prediction, w.pose[:, :2], self.collided)
        self._prediction = None if prediction is None else np.array(prediction, np.float32)  # a copy: reset zeroes rows
        self.prev_action = actions.astype(np.float32)
        terminated = (~self.wanted.any(1)) | (w.collision_count > c.max_collisions)
        truncated = ~terminated & (self.steps >= c.max_steps)
        self._update_labels()
        return reward.astype(np.float32), terminated, truncated, found_now

    def _closest_remaining(self) -> np.ndarray:
        """[N] geodesic distance to the closest still-wanted target (inf when none is left)."""
        return np.where(self.wanted, self.dist, np.inf).min(1)

    def success(self) -> np.ndarray:
        return self.num_found >= self.k

    def _update_labels(self) -> None:
        """Ground truth at the current pose: the waypoint bin/angle towards the
        closest remaining target, that target's bearing and geodesic distance."""
        w = self.world
        d = np.where(self.wanted, self.dist, np.inf)
        closest = np.argmin(d, axis=1)
        _, angle, bins = w.waypoint(closest)
        rows = np.arange(self.num_envs)
        vec = w.goal_xy[rows, closest] - w.pose[:, :2]
        bearing = np.arctan2(vec[:, 1], vec[:, 0]) - w.pose[:, 2]
        has = np.isfinite(d[rows, closest])
        self.labels["waypoint_bin"][:] = np.where(has, bins, 0)
        self.labels["waypoint_angle"][:] = np.where(has, angle, 0.0)
        self.labels["goal_angle"][:] = np.where(has, np.pi - np.mod(np.pi - bearing, 2 * np.pi), 0.0)
        self.labels["goal_bin"][:] = angle_bin(self.labels["goal_angle"], self.num_bins)
        self.labels["goal_dist"][:] = np.where(has, d[rows, closest], 0.0)
        # is the closest target already on the map?  Only then is its direction inferable
        # from the observation; before, the label is an exploration guess (diagnostics)
        self.labels["target_seen"][:] = has & self.map.seen[rows, closest]

    # -- observations -------------------------------------------------------------
    @property
    def slots(self) -> dict[str, slice]:
        """The state vector's layout for the acting model's inputs (:mod:`mosab.task.state`)."""
        return self.inputs.slots(self.num_bins, self.task_cfg.history, self.task_cfg.num_categories)

    def state(self, coarse: np.ndarray | None = None) -> np.ndarray:
        """float32 [N, D] robot-state vector (slots documented in :mod:`mosab.task.state`);
        ``coarse``: this step's coarse crops, if made already (the target slot reads them)."""
        s, h, b = self.slots, self.history, self.num_bins
        out = np.zeros((self.num_envs, state_dim_of(s)), np.float32)
        out[:, s["direction"]] = np.where(self.pred_episode[:, None], h.last_pred, self.gt_direction())
        out[:, s["pred_history"]] = h.preds.reshape(self.num_envs, -1)
        out[:, s["pose_var"]] = h.pose_var()
        out[:, s["pred_circvar"]] = h.pred_circvar()[:, None]
        out[:, s["collision"]] = self.collided[:, None]
        out[:, s["collision_recent"]] = h.collisions.mean(1, keepdims=True)
        out[:, s["prev_action"]] = self.prev_action
        out[:, s["goal"]] = self.goal_vector()
        if "target" in s:
            coarse = self.crops()[0] if coarse is None else coarse
            out[:, s["target"]] = target_path_closeness(coarse, self.palette, self.obs_cfg.coarse_m, b)
        return out

    def gt_direction(self) -> np.ndarray:
        """float32 [N, B]: the ground-truth direction input, one-hot on the label's bin."""
        goal = self.task_cfg.direction_label == "goal"
        return np.eye(self.num_bins, dtype=np.float32)[self.labels["goal_bin" if goal else "waypoint_bin"]]

    def goal_vector(self) -> np.ndarray:
        """float32 [N, C]: 1 for each still-wanted category."""
        g = np.zeros((self.num_envs, self.task_cfg.num_categories), np.float32)
        rows, slots_ = np.nonzero(self.wanted)
        g[rows, self.category[rows, slots_]] = 1.0
        return g

    def crops(self) -> tuple[np.ndarray, np.ndarray]:
        """uint8 [N, 3, S, S] coarse and fine egocentric crops with the prediction overlay."""
        o = self.obs_cfg
        coarse = egocentric_crops(self.map, self.world, o.coarse_px, o.coarse_m, self._prediction)
        fine = egocentric_crops(self.map, self.world, o.fine_px, o.fine_m, self._prediction)
        return coarse, fine

    def observe(self) -> dict[str, np.ndarray]:
        coarse, fine = self.crops()
        return {"coarse_map": coarse, "fine_map": fine, "state": self.state(coarse), "goal": self.goal_vector(),
                **{k: v.copy() for k, v in self.labels.items()}}

    def info(self) -> dict[str, np.ndarray]:
        """Per-env episode statistics (evaluation, logging)."""
        w = self.world
        return {"num_found": self.num_found.copy(), "k": self.k.copy(), "steps": self.steps.copy(),
                "success": self.success(), "collisions": w.collision_count.copy(),
                "path_length": w.path_length.astype(np.float32), "ref_optimal": self.ref_optimal.astype(np.float32),
                "ref_greedy": self.ref_greedy.astype(np.float32), "pred_episode": self.pred_episode.copy()}


def _episode_dict(ep: Episode) -> dict:
    """An episode spec as plain tuples (checkpoints load with ``weights_only=True``)."""
    return {"scene_index": int(ep.scene_index), "start": tuple(ep.start), "categories": tuple(ep.categories),
            "targets": tuple(tuple(t) for t in ep.targets), "distractors": tuple(tuple(d) for d in ep.distractors)}





def build_task(cfg, num_envs: int | None = None, seed: int | None = None,
               scene_count: int | None = None) -> SearchTask:
    """A :class:`SearchTask` from the composed config (``scenes``, ``world``, ``task``, ``obs``);
    with ``scene_count`` over the source's first scenes only (its world's buffers fit them)."""
    from omegaconf import OmegaConf

    from mosab.sim.sources import make_source
    from mosab.task.episodes import SceneSubset

    world = OmegaConf.to_container(cfg.world, resolve=True)
    if num_envs is not None:
        world["num_envs"] = int(num_envs)
    world_cfg = WorldConfig.from_dict(world)
    source = make_source(cfg.scenes, world_cfg.cell_m, world_cfg.robot.radius_m)
    if scene_count is not None:
        source = SceneSubset(source, scene_count)
    obs = OmegaConf.to_container(cfg.obs, resolve=True)
    try:
        obs_cfg = ObsConfig(**obs)
    except TypeError as err:
        raise ConfigError(f"obs: {err}") from None
    task_cfg = TaskConfig.from_dict(OmegaConf.to_container(cfg.task, resolve=True))
    return SearchTask(source, task_cfg, world_cfg, obs_cfg, seed=int(cfg.seed if seed is None else seed))
