"""``mosab bench sb3``: Stable-Baselines3's PPO as a peer of mosab's trainer, on the same work.

Both sides train on the same env (scenes, seed, ``world.num_envs``, preset), with
mosab's map encoder (built by :func:`mosab.agents.policy.build_model` from the
config) and the same actor/critic widths, the same PPO settings and the same env
steps per measurement: ``bench.updates`` updates of ``num_envs x rollout_steps``,
each side warmed up by one untimed update first. Measurements alternate mosab,
SB3, mosab, SB3 ... (``bench.repeats`` pairs) in one process, and each pair gives
one ratio mosab/SB3; ``ratio_median`` is the median of those paired ratios (robust
to the shared machine's drift; with one pair it is ``mosab_env_steps_per_s /
sb3_env_steps_per_s``). Both sides run with ``train.threads`` torch threads.

What differs, and cannot be made equal:
- fusion: SB3 concatenates [map features, state] before its two 64-unit tanh layers,
  which is mosab's ``model.fusion=early``; mosab's default late fusion adds a state
  MLP and a 32-wide LayerNorm'd map projection (pass ``model.fusion=early`` to
  compare the same MLP).
- the prediction head: SB3 has none, so its env gets no prediction (no overlay on
  the crops, ground-truth direction input); mosab runs and trains its head
  (``head=none`` drops it).
- the env: one batched task of N envs (mosab) vs N single-env gym tasks in a VecEnv
  (SB3); mosab's curriculum decides the episode kind, SB3's episodes are all
  ground-truth ones.
- the batch pipeline: mosab scales the crops once per batch and stores values for
  GAE; SB3 scales per minibatch (its ``preprocess_obs``), bootstraps truncated
  steps one env at a time, and orthogonally initialises the encoder too (no speed
  effect).
- bf16: not SB3's habit, but the extractor autocasts the encoder like mosab's
  trainer (``train.bf16``) and uses channels_last (``train.channels_last``), so
  that both sides compute the same convolutions; SB3's MLPs and loss stay fp32 as
  mosab's do.
"""
from __future__ import annotations

import functools
import tempfile
import time
from pathlib import Path

import numpy as np
from omegaconf import OmegaConf

from mosab.bench_updates import ppo_alone, time_train_updates, train_update
from mosab.errors import ConfigError
from mosab.precision import use_bf16



def bench_sb3(cfg) -> dict:
    _require_sb3()
    import torch

    from mosab.runinfo import set_threads
    from mosab.train.ppo import Trainer

    kind = str(cfg.bench.sb3_vec)  # checked when the job starts (mosab/guard.py)
    t = cfg.train
    updates, pairs, threads = int(cfg.bench.updates), int(cfg.bench.repeats), int(t.threads)
    cfg = ppo_alone(cfg)
    with tempfile.TemporaryDirectory() as tmp:
        trainer = Trainer(cfg, Path(tmp))
        n = trainer.task.num_envs
        per_update = n * int(t.rollout_steps)
        venv, vec_kind, probe = _vec_env(cfg, kind, steps=min(int(t.rollout_steps), 64))
        model = _sb3_ppo(cfg, venv)
        if bool(t.channels_last):  # after SB3's orthogonal init, which cannot view channels_last weights
            model.policy.features_extractor.encoder.to(memory_format=torch.channels_last)
        set_threads(threads)  # the Trainer set them too; SB3 never changes them
        sb3_update_s = _time_sb3_updates(model)
        train_update(trainer)  # warm-ups, not timed
        model.learn(per_update)
        mosab_sps, sb3_sps, mosab_update, sb3_update, ceilings = [], [], [], [], []
        try:
            for i in range(pairs):
                wall, t_update = time_train_updates(trainer, updates)
                mosab_sps.append(per_update * updates / wall)
                mosab_update.append(t_update / wall)
                sb3_update_s[0], t0 = 0.0, time.perf_counter()
                model.learn(per_update * updates, reset_num_timesteps=False)  # exactly `updates` rollouts + trainings
                sb3_wall = time.perf_counter() - t0
                sb3_sps.append(per_update * updates / sb3_wall)
                sb3_update.append(sb3_update_s[0] / sb3_wall)
                ceilings.append(sb3_wall / t_update)
                print(f"pair {i + 1}/{pairs}: mosab {mosab_sps[-1]:.1f} env-steps/s, sb3 {sb3_sps[-1]:.1f} "
                      f"env-steps/s, ratio {mosab_sps[-1] / sb3_sps[-1]:.3f}; update share mosab {mosab_update[-1]:.2f}, "
                      f"sb3 {sb3_update[-1]:.2f}", flush=True)
        finally:
            venv.close()
    ratios = [a / b for a, b in zip(mosab_sps, sb3_sps)]
    print(f"median ratio mosab/sb3: {float(np.median(ratios)):.3f} (sb3 on {vec_kind})", flush=True)
    return {"what": "sb3", "num_envs": n, "rollout_steps": int(t.rollout_steps), "minibatch": int(t.minibatch),
            "epochs": int(t.epochs), "updates": updates, "repeats": pairs, "train_threads": threads,
            "coarse_px": int(cfg.obs.coarse_px), "fine_px": int(cfg.obs.fine_px), "bf16": use_bf16(t.bf16, cfg.device),
            "fusion": str(cfg.model.fusion), "head": str(cfg.model.head.name),
            "sb3_vec_env": vec_kind, "sb3_vec_probe_env_steps_per_s": probe,
            "mosab_env_steps_per_s": round(float(np.median(mosab_sps)), 1),
            "sb3_env_steps_per_s": round(float(np.median(sb3_sps)), 1),
            "mosab_env_steps_per_s_by_pair": [round(v, 1) for v in mosab_sps],
            "sb3_env_steps_per_s_by_pair": [round(v, 1) for v in sb3_sps],
            "ratios": [round(r, 3) for r in ratios], "ratio_median": round(float(np.median(ratios)), 3),
            # the update's share of each side's time, and the ratio mosab would reach were its
            # rollout free (SB3's time over mosab's update alone): the same network and PPO
            # settings give both sides the same update, so this bounds what a faster
            # rollout can buy
            "mosab_share_update": round(float(np.median(mosab_update)), 3),
            "sb3_share_update": round(float(np.median(sb3_update)), 3),
            "ratio_ceiling_free_rollout": round(float(np.median(ceilings)), 3)}


def _time_sb3_updates(model) -> list[float]:
    """Sum the seconds of SB3's training phase (``PPO.train``, called by ``learn`` after each
    rollout) into the returned one-item list, which the caller zeroes before a measurement."""
    spent = [0.0]
    train = model.train

    def timed() -> None:
        t0 = time.perf_counter()
        train()
        spent[0] += time.perf_counter() - t0

    model.train = timed  # an instance attribute: learn() calls self.train()
    return spent


def _require_sb3() -> None:
    try:
        import stable_baselines3  # noqa: F401
    except ImportError:
        raise ConfigError('`mosab bench sb3` needs stable-baselines3: install the sb3 extra '
                          '(pip install -e ".[sb3]")') from None


# -- the env ------------------------------------------------------------------------
def _env_args(cfg) -> dict:
    """One gym env's settings as plain data (they pickle into SubprocVecEnv's workers): the
    training episodes, as mosab's trainer has them."""
    from mosab.task.config import training_task

    cfg = training_task(cfg)
    return {k: OmegaConf.to_container(cfg[k], resolve=True) for k in ("scenes", "world", "task", "obs")}


def _make_env(args: dict, scenes=None):
    """The task as a gym env (num_envs = 1) with the settings of :func:`mosab.task.core.build_task`."""
    from mosab.sim.sources import make_source
    from mosab.sim.world import WorldConfig
    from mosab.task.config import TaskConfig
    from mosab.task.core import ObsConfig
    from mosab.task.gym_env import MultiObjectSearchGym

    world = WorldConfig.from_dict(args["world"])
    if scenes is None:
        scenes = make_source(args["scenes"], world.cell_m, world.robot.radius_m)
    return MultiObjectSearchGym(scenes, TaskConfig.from_dict(args["task"]), world, ObsConfig(**args["obs"]))


def _make_vec(cfg, kind: str):
    from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv

    args, n = _env_args(cfg), int(cfg.world.num_envs)
    if kind == "dummy":  # in one process the envs share one scene pool (and its cache), as mosab's batch does
        from mosab.sim.sources import make_source

        scenes = make_source(args["scenes"], float(cfg.world.cell_m), float(cfg.world.robot.radius_m))
        return DummyVecEnv([functools.partial(_make_env, args, scenes) for _ in range(n)])
    return SubprocVecEnv([functools.partial(_make_env, args) for _ in range(n)])


def _vec_env(cfg, kind: str, steps: int):
    """SB3's VecEnv of ``world.num_envs`` gym envs: ``kind``, or for ``auto`` the faster
    of dummy and subproc over ``steps`` random-action steps (the other is closed).
    Returns (venv, its kind, the probe's env-steps/s by kind or None)."""
    if kind != "auto":
        return _make_vec(cfg, kind), kind, None
    venvs, probe = {}, {}
    for k in ("dummy", "subproc"):
        venvs[k] = venv = _make_vec(cfg, k)
        rng = np.random.default_rng(int(cfg.seed))
        actions = rng.uniform(-1, 1, size=(steps + 2, venv.num_envs, 2)).astype(np.float32)
        venv.seed(int(cfg.seed))
        venv.reset()
        for a in actions[:2]:  # warm-up: workers' first steps (numba cache loads)
            venv.step(a)
        t0 = time.perf_counter()
        for a in actions[2:]:
            venv.step(a)
        probe[k] = round(venv.num_envs * steps / (time.perf_counter() - t0), 1)
    best = max(probe, key=probe.get)
    for k, venv in venvs.items():
        if k != best:
            venv.close()
    print(f"sb3 vec env: {best} (probe env-steps/s: {probe})", flush=True)
    return venvs[best], best, probe


# -- the model ----------------------------------------------------------------------
def _sb3_ppo(cfg, venv):
    """SB3's PPO with mosab's encoder and widths and the config's PPO settings."""
    from stable_baselines3 import PPO
    from torch import nn

    t, m = cfg.train, cfg.model
    h = int(m.hidden)
    policy_kwargs = dict(
        features_extractor_class=_extractor_class(),
        features_extractor_kwargs={"cfg": OmegaConf.to_container(cfg, resolve=True)},
        net_arch=dict(pi=[h, h], vf=[h, h]), activation_fn=nn.Tanh,
        log_std_init=float(m.action.get("log_std_init", 0.0)),  # mosab's diffdrive_gaussian: state-independent std (none for discrete)
        optimizer_kwargs=dict(eps=float(t.adam_eps), fused=bool(t.fused_adam)))  # mosab's Adam settings
    return PPO("MultiInputPolicy", venv, learning_rate=float(t.lr), n_steps=int(t.rollout_steps),
               batch_size=int(t.minibatch), n_epochs=int(t.epochs), gamma=float(t.gamma),
               gae_lambda=float(t.gae_lambda), clip_range=float(t.clip), ent_coef=float(t.entropy),
               vf_coef=float(t.value_coef), max_grad_norm=float(t.max_grad_norm), normalize_advantage=True,
               seed=int(cfg.seed), device=str(cfg.device), verbose=0, policy_kwargs=policy_kwargs)


def _extractor_class():
    """A ``BaseFeaturesExtractor`` (defined here: stable-baselines3 is optional)."""
    import torch
    from stable_baselines3.common.torch_layers import BaseFeaturesExtractor

    from mosab.agents.policy import build_model

    class MosabMapExtractor(BaseFeaturesExtractor):
        """mosab's MapEncoder over ``coarse_map`` and ``fine_map`` (SB3 hands them over
        scaled to [0, 1], which the encoders accept), concatenated with ``state``."""

        def __init__(self, observation_space, cfg: dict):
            c = OmegaConf.create(cfg)
            # the encoder exactly as the trainer builds it (the rest of the model is dropped)
            encoder = build_model(c, observation_space, int(c.world.geodesic.num_bins), int(c.task.history),
                                  int(c.task.num_categories)).encoder.module
            super().__init__(observation_space, encoder.out_dim + observation_space["state"].shape[0])
            self.encoder, self.bf16 = encoder, use_bf16(c.train.bf16, c.device)

        def forward(self, obs: dict) -> torch.Tensor:
            with torch.autocast(obs["state"].device.type, dtype=torch.bfloat16, enabled=self.bf16):
                feat = self.encoder(obs["coarse_map"], obs["fine_map"])
            return torch.cat([feat.float(), obs["state"]], -1)

    return MosabMapExtractor
