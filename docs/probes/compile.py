"""Probe (the training-speed work of 2026-12-19): torch.compile of the two NatureCNN encoders
of `preset=cpu_nature` (the CPU preset until 2026-12-20), forward +
backward on a 512-sample minibatch (64 and 48 px, bf16 autocast, channels_last), eager
vs compiled, A B A B in one process. Prints JSON.

    .venv/bin/python docs/probes/compile.py [torch threads, default 1]
"""
import json
import statistics as st
import sys
import time

import torch
from torch import nn

from mosab.agents.encoders import nature_cnn  # run from the repo root with its venv

torch.set_num_threads(int(sys.argv[1]) if len(sys.argv) > 1 else 1)
torch.manual_seed(0)


def make():
    return nn.ModuleList([nature_cnn(64, 256), nature_cnn(48, 256)]).to(memory_format=torch.channels_last)


eager, comp = make(), make()
comp.load_state_dict(eager.state_dict())
cfw = [torch.compile(e) for e in comp]
xs = [torch.rand(512, 3, s, s).contiguous(memory_format=torch.channels_last) for s in (64, 48)]


def step(mods):
    with torch.autocast("cpu", dtype=torch.bfloat16):
        loss = sum(m(x).float().square().mean() for m, x in zip(mods, xs))
    loss.backward()


def timeit(mods, n=10):
    t0 = time.perf_counter()
    for _ in range(n):
        step(mods)
    return (time.perf_counter() - t0) / n


t0 = time.perf_counter()
step(cfw)
step(cfw)
compile_s = time.perf_counter() - t0
step(list(eager))
res = {"eager": [], "compiled": []}
for _ in range(3):
    res["eager"].append(timeit(list(eager)))
    res["compiled"].append(timeit(cfw))
print(json.dumps({"threads": torch.get_num_threads(), "compile_s": round(compile_s, 1),
                  **{k + "_ms": [round(1e3 * v, 1) for v in vs] for k, vs in res.items()},
                  "speedup": round(st.median(res["eager"]) / st.median(res["compiled"]), 3)}))
