"""Probe (the training-speed work of 2026-12-19): does double-buffered collection (the
env steps one half of the envs in a thread while the policy acts on the other half) pay
on this CPU?
Times one rollout (64 envs x 64 steps, CPU preset) serially vs. as two 32-env halves
overlapped, A B A B in one process, with `threads` torch threads. Prints JSON.

    .venv/bin/python docs/probes/overlap.py [torch threads, default 2]
"""
import json
import sys
import tempfile
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np
import torch
from hydra import compose, initialize_config_module
from torchrl.envs.utils import ExplorationType, set_exploration_type

from mosab.task.core import StateInputs, build_task
from mosab.task.torchrl_env import MultiObjectSearchEnv
from mosab.train.ppo import Trainer, training_task

threads = int(sys.argv[1]) if len(sys.argv) > 1 else 2
with initialize_config_module("mosab.conf", version_base="1.3"):
    cfg = compose("config", overrides=["command=train", "preset=cpu", f"train.threads={threads}"])
tmp = tempfile.mkdtemp()
tr = Trainer(cfg, Path(tmp))
T = int(cfg.train.rollout_steps)


def half_env(seed):
    task = build_task(training_task(cfg), num_envs=32)
    task.episode_mode = tr.curriculum.draw
    task.inputs = StateInputs.of(cfg.model)
    task.seed(seed)
    return MultiObjectSearchEnv(task)


envs = [half_env(1), half_env(2)]
tds = [e.reset() for e in envs]
pool = ThreadPoolExecutor(1)
tr.modules.eval()


def serial():
    t0 = time.perf_counter()
    tr.collect()
    return time.perf_counter() - t0


def overlapped():
    t0 = time.perf_counter()
    with torch.no_grad(), set_exploration_type(ExplorationType.RANDOM):
        a, b = envs
        tr.act(tds[0])
        fut = pool.submit(a.step_and_maybe_reset, tds[0])
        for t in range(T):
            tr.act(tds[1])
            _, tds[0] = fut.result()
            fut = pool.submit(b.step_and_maybe_reset, tds[1])
            if t + 1 < T:
                tr.act(tds[0])
            _, tds[1] = fut.result()
            if t + 1 < T:
                fut = pool.submit(a.step_and_maybe_reset, tds[0])
    return time.perf_counter() - t0


serial(), overlapped()  # warm-up
res = {"serial": [], "overlapped": []}
for _ in range(3):
    res["serial"].append(serial())
    res["overlapped"].append(overlapped())
med = {k: float(np.median(v)) for k, v in res.items()}
print(json.dumps({"threads": threads, "samples": 64 * T, **{f"{k}_s": [round(x, 3) for x in v] for k, v in res.items()},
                  "serial_steps_per_s": round(64 * T / med["serial"]), "overlapped_steps_per_s": round(64 * T / med["overlapped"]),
                  "speedup": round(med["serial"] / med["overlapped"], 3)}))
