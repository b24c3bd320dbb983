"""``mosab bench <what>``: speed measurements that end with one JSON line on stdout
(and ``mosab bench fuzz``: the world's invariants over ``bench.steps`` random env steps).

Figures are medians over ``bench.repeats`` runs measured side by side in one
process; the machine is shared and noisy, so compare ratios from the same run.
"""
from __future__ import annotations

import json
import os
import time

import numpy as np
from omegaconf import OmegaConf

from mosab import io
from mosab.bench_sb3 import bench_sb3  # stable-baselines3, an optional extra, is imported only when it runs
from mosab.bench_updates import ppo_alone, time_train_updates, train_update
from mosab.errors import ConfigError
from mosab.precision import native_bf16
from mosab.runinfo import cpu_model, set_threads


def run(cfg, run_dir):
    benches = {"world": bench_world, "env": bench_env, "train": bench_train, "fuzz": bench_fuzz, "sb3": bench_sb3,
               "predictor": bench_predictor, "adaptation": bench_adaptation}
    if cfg.what not in benches:
        raise ConfigError(f"unknown benchmark {cfg.what!r}; choose one of: {', '.join(benches)} (mosab bench <what>)")
    set_threads(int(cfg.bench.threads), torch_too=False)
    result = benches[cfg.what](cfg)
    profile = result.pop("profile", None)  # bench train with bench.profile: torch.profiler's table
    if profile is not None:
        io.write_text(run_dir / "profile.txt", profile)
        result["profile"] = str(run_dir / "profile.txt")
    result.update({"threads": int(cfg.bench.threads), "cpu": cpu_model(), "bf16_native_cpu": native_bf16("cpu"),
                   "cpu_count": os.cpu_count()})
    io.write_json(run_dir / "bench.json", result)
    print(json.dumps(result, sort_keys=True), flush=True)
    return result


def _times(fn, repeats: int) -> list[float]:
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return times


def _median_time(fn, repeats: int) -> float:
    return float(np.median(_times(fn, repeats)))


def _rate_spread(work: float, times: list[float]) -> dict:
    """``work`` per second over the repeats: min, median and max, so that a reader
    can tell the noise of a shared machine from a regression."""
    rates = work / np.asarray(times)
    return {"min": round(float(rates.min()), 1), "median": round(float(np.median(rates)), 1),
            "max": round(float(rates.max()), 1)}


def bench_world(cfg) -> dict:
    """Random-action rollouts (motion + camera scan) for each ``bench.num_envs``, plus
    apartment generation, iGibson load and geodesic-field times."""
    from mosab.sim import geodesic
    from mosab.sim.scene import Scene, SemanticClass, traversable_from_classes
    from mosab.sim.sources import ProceduralSource, make_source
    from mosab.sim.world import World, WorldConfig

    world_cfg = OmegaConf.to_container(cfg.world, resolve=True)
    steps, repeats = int(cfg.bench.steps), int(cfg.bench.repeats)
    rng = np.random.default_rng(int(cfg.seed))
    radius = float(cfg.world.robot.radius_m)
    pool = ProceduralSource("train", num_scenes=8, base_seed=int(cfg.seed), cell_m=float(cfg.world.cell_m),
                            robot_radius_m=radius, apartment=OmegaConf.to_container(cfg.scenes.apartment)
                            if cfg.scenes.source == "procedural" else None)
    scenes = make_source(cfg.scenes, float(cfg.world.cell_m), radius) if cfg.scenes.source != "procedural" else pool
    out: dict = {"what": "world", "scene_source": cfg.scenes.source, "steps": steps, "repeats": repeats}
    by_n, spread, scan_ms, motion_ms = {}, {}, {}, {}
    for n in [int(v) for v in cfg.bench.num_envs]:
        world = World(scenes, WorldConfig.from_dict({**world_cfg, "num_envs": n}), seed=int(cfg.seed))
        actions = rng.uniform(-1, 1, size=(steps, n, 2))

        def rollout(world=world, actions=actions):
            for a in actions:
                world.step(a)
                world.scan()

        rollout()  # warm-up: JIT compilation and caches
        spread[str(n)] = _rate_spread(n * steps, _times(rollout, repeats))
        by_n[str(n)] = spread[str(n)]["median"]
        t_scan = _median_time(lambda w=world: [w.scan() for _ in range(200)], repeats) / 200
        t_move = _median_time(lambda w=world, a=actions[0]: [w.step(a) for _ in range(200)], repeats) / 200
        scan_ms[str(n)], motion_ms[str(n)] = round(t_scan * 1e3, 4), round(t_move * 1e3, 4)
    out.update(env_steps_per_s_by_num_envs=by_n, env_steps_per_s_spread_by_num_envs=spread,
               scan_ms_by_num_envs=scan_ms, motion_ms_by_num_envs=motion_ms)
    out["num_envs"] = 16 if "16" in by_n else int(next(iter(by_n)))
    out["env_steps_per_s"] = by_n[str(out["num_envs"])]

    # apartment generation, fresh seeds (no cache)
    gen = ProceduralSource("train", num_scenes=10_000, base_seed=int(cfg.seed) + 1, cell_m=float(cfg.world.cell_m),
                           robot_radius_m=radius)
    gen_times = []
    for i in range(10):
        t0 = time.perf_counter()
        gen[i]
        gen_times.append(time.perf_counter() - t0)
    out["apartment_gen_s_median"] = round(float(np.median(gen_times)), 4)
    out["apartment_gen_s_max"] = round(float(np.max(gen_times)), 4)

    out.update(_bench_igibson(float(cfg.world.cell_m)))

    # geodesic field on a 700x700 grid: an open room with a wall and a door
    classes = np.zeros((700, 700), np.uint8)
    classes[[0, -1], :] = classes[:, [0, -1]] = SemanticClass.WALL
    classes[100:, 350:354] = SemanticClass.WALL
    classes[640:670, 350:354] = SemanticClass.FREE
    room = Scene("bench-700", classes, traversable_from_classes(classes, float(cfg.world.cell_m), radius),
                 float(cfg.world.cell_m))
    src = np.array([[50, 50]])
    gc = cfg.world.geodesic
    for name, kwargs in {"metric": {}, "penalised": dict(clearance_m=room.clearance_m(), margin_m=float(gc.margin_m),
                                                         penalty=float(gc.penalty))}.items():
        for conn in (8, 16):
            fn = lambda kw=kwargs, c=conn: geodesic.distance_field(room.traversable, src, room.cell_m,
                                                                    connectivity=c, **kw)
            fn()
            out[f"geodesic_field_ms_700_{name}_{conn}"] = round(_median_time(fn, repeats) * 1e3, 2)
    out["geodesic_field_ms_700"] = out[f"geodesic_field_ms_700_metric_{int(gc.connectivity)}"]
    return out


def _bench_igibson(cell_m: float) -> dict:
    from mosab.sim import igibson
    from mosab.sim.sources import resolve_root
    from mosab.errors import SceneError

    try:
        root = resolve_root("../shared/scenes/igibson")
    except SceneError:
        return {"igibson_load_s_median": None}
    times = []
    for name in igibson.available_scenes(root):
        t0 = time.perf_counter()
        igibson.load_igibson_scene(root, name, cell_m)
        times.append(time.perf_counter() - t0)
    return {"igibson_load_s_median": round(float(np.median(times)), 4) if times else None,
            "igibson_scenes": len(times)}


def bench_env(cfg) -> dict:
    """The task env for ``world.num_envs`` envs with random actions and predictions:
    world + mapping + both crops + state per step, resets (with geodesic fields),
    and memory per env."""
    from mosab.task.core import build_task

    task = build_task(cfg)
    n, steps, repeats = task.num_envs, int(cfg.bench.steps), int(cfg.bench.repeats)
    rng = np.random.default_rng(int(cfg.seed))
    actions = rng.uniform(-1, 1, size=(steps, n, 2))
    preds = rng.dirichlet(np.ones(task.num_bins), size=(steps, n)).astype(np.float32)
    parts = {"step": 0.0, "observe": 0.0}

    def rollout():
        for a, p in zip(actions, preds):
            t0 = time.perf_counter()
            task.step(a, p)
            t1 = time.perf_counter()
            task.observe()
            parts["step"] += t1 - t0
            parts["observe"] += time.perf_counter() - t1

    rollout()  # warm-up (JIT, buffers)
    parts.update(step=0.0, observe=0.0)
    spread = _rate_spread(n * steps, _times(rollout, repeats))
    reset_times = []
    for i in range(10):
        t0 = time.perf_counter()
        task.reset(np.array([i % n]))
        reset_times.append(time.perf_counter() - t0)
    w, m = task.world, task.map
    per_env = sum(a.nbytes for a in (w.classes, w.trav, w.fields, m.codes)) + \
        (w.fields_pen.nbytes if w.fields_pen is not w.fields else 0)
    total = parts["step"] + parts["observe"]
    return {"what": "env", "num_envs": n, "coarse_px": int(cfg.obs.coarse_px), "fine_px": int(cfg.obs.fine_px),
            "scene_source": cfg.scenes.source, "steps": steps, "repeats": repeats,
            "env_steps_per_s": spread["median"], "env_steps_per_s_spread": spread,
            "share_step_world_map": round(parts["step"] / total, 3),
            "share_observe_crops_state": round(parts["observe"] / total, 3),
            "reset_ms_median": round(float(np.median(reset_times)) * 1e3, 2),
            "memory_mb_per_env": round(per_env / n / 2**20, 2)}


def count_flops(fn) -> int:
    """FLOPs of the convolutions and matmuls ``fn()`` runs (forward and backward), with
    the formulas of torch's FlopCounterMode, whose module tracker cannot hash
    TensorDictModules."""
    from torch.utils._python_dispatch import TorchDispatchMode
    from torch.utils.flop_counter import flop_registry

    class Count(TorchDispatchMode):
        total = 0

        def __torch_dispatch__(self, func, types, args=(), kwargs=None):
            out = func(*args, **(kwargs or {}))
            formula = flop_registry.get(func._overloadpacket)
            if formula is not None:
                self.total += formula(*args, **(kwargs or {}), out_val=out)
            return out

    with Count() as count:
        fn()
    return count.total


def update_gflop(trainer) -> float:
    """GFLOP of one learning phase (the advantages, every minibatch's forward and backward) on a
    fresh rollout: with that phase's seconds, the rate its arithmetic runs at."""
    batch = trainer.rollout()
    return count_flops(lambda: trainer.learn(batch)) / 1e9


def matmul_gflop_per_s(bf16: bool, size: int = 1024, repeats: int = 5) -> float:
    """GFLOP/s of a square matmul in the update's precision on the current torch threads:
    what the cores reach on the kernel that suits them best (the ceiling the update is read against)."""
    import torch

    a, b = (torch.randn(size, size, dtype=torch.bfloat16 if bf16 else torch.float32) for _ in range(2))
    a @ b  # warm-up: oneDNN picks and caches its kernel
    return 2 * size**3 / _median_time(lambda: a @ b, repeats) / 1e9


def bench_train(cfg) -> dict:
    """End-to-end PPO training (collect + GAE + update) for the configured preset:
    env-steps/s and the share of time in the env, the rollout forward and the update;
    with ``bench.side_by_side``, also two 1-thread training processes run together
    (how a study uses 2 cores)."""
    import tempfile
    from pathlib import Path

    from mosab.train.ppo import Trainer

    updates, arm_cfg = int(cfg.bench.updates), cfg
    cfg = ppo_alone(cfg)
    with tempfile.TemporaryDirectory() as tmp:
        trainer = Trainer(cfg, Path(tmp))
        num_envs = trainer.task.num_envs
        per_update = num_envs * int(cfg.train.rollout_steps)
        train_update(trainer)  # warm-up
        wall, t_update = time_train_updates(trainer, updates)
        timers, trainer_bf16 = dict(trainer.timers), trainer.bf16
        gflop = update_gflop(trainer)  # after the timing: the counter slows what it counts
        peak = matmul_gflop_per_s(trainer_bf16)
        t0 = time.perf_counter()
        if int(cfg.train.eval_every):
            trainer.periodic_eval()
        periodic_s = time.perf_counter() - t0
        profile = _profile_update(trainer) if bool(cfg.bench.profile) else None
        del trainer  # its envs and batch buffers must not sit in memory beside the two processes below
    steps = per_update * updates
    out = {"what": "train", "arm": str(cfg.arm), "num_envs": num_envs,
           "coarse_px": int(cfg.obs.coarse_px), "fine_px": int(cfg.obs.fine_px),
           "encoders": [str(cfg.model.encoder.coarse.name) if cfg.model.encoder.coarse else None,
                        str(cfg.model.encoder.fine.name) if cfg.model.encoder.fine else None],
           "rollout_steps": int(cfg.train.rollout_steps), "minibatch": int(cfg.train.minibatch),
           "epochs": int(cfg.train.epochs), "bf16": trainer_bf16, "updates": updates,
           "env_steps_per_s": round(steps / wall, 1),
           "share_env": round(timers["env"] / wall, 3),
           "share_forward": round(timers["forward"] / wall, 3),
           "share_update": round(t_update / wall, 3),
           # why the update costs what it does: its arithmetic, and the rate it reaches
           # against a matmul's in the same precision on the same threads
           "update_s": round(t_update / updates, 3), "update_gflop": round(gflop, 1),
           "update_gflop_per_s": round(gflop * updates / t_update, 1),
           "matmul_gflop_per_s": round(peak, 1), "update_peak_frac": round(gflop * updates / t_update / peak, 3),
           "hours_per_4_5M_steps": round(4.5e6 / (steps / wall) / 3600, 2),
           "aggregate_env_steps_per_s": None, "side_by_side_env_steps_per_s": None}
    if bool(cfg.bench.side_by_side):
        rates = _side_by_side(cfg, updates)
        out.update(aggregate_env_steps_per_s=round(sum(rates), 1),
                   side_by_side_env_steps_per_s=[round(r, 1) for r in rates])
    side = out["side_by_side_env_steps_per_s"]
    rate = sum(side) / len(side) if side else out["env_steps_per_s"]  # a study's job, else one run
    out.update(_pipeline_minutes(arm_cfg, rate, periodic_s, per_update))
    if profile is not None:
        out["profile"] = profile
    return out


def _profile_update(trainer, rows: int = 30) -> str:
    """torch.profiler's table of one learning phase (advantages and update) on a fresh rollout,
    operators by their own CPU time: where an update's time goes."""
    from torch.profiler import ProfilerActivity, profile

    batch = trainer.rollout()
    with profile(activities=[ProfilerActivity.CPU]) as prof:
        trainer.learn(batch)
    return prof.key_averages().table(sort_by="self_cpu_time_total", row_limit=rows)


def _pipeline_minutes(cfg, ppo_rate: float, periodic_s: float, per_update: int) -> dict:
    """The time to a shipped agent: the arm's whole pipeline at ``train.total_steps``, extrapolated
    from timed shares. The pre-training stage runs on ``bench.pretrain_share`` of its teacher steps
    (its collection and its epochs both scale with them), on one thread with ``bench.side_by_side``
    (a study's job; the other job's load on the cores is not in it: a lower bound); PPO runs at ``ppo_rate`` (with
    ``bench.side_by_side`` one of two 1-thread jobs: two seeds in that time, as a study runs); each
    periodic evaluation costs what one with fresh weights took (they drive to the step limit more
    often than a trained agent: an upper bound). The final evaluation is not in it."""
    from mosab.agents.checkpoint_io import load
    from mosab.pretrain import stage

    init, minutes_pretrain, pretrain_steps = cfg.model.init, 0.0, 0
    threads = 1 if bool(cfg.bench.side_by_side) else int(cfg.train.threads)  # as the PPO rate's jobs ran
    if init is not None and str(init) == stage.PRETRAIN:
        p = cfg.pretrain
        pretrain_steps = int(p.steps) * int(p.num_envs)
        share = max(int(p.stride), round(int(p.steps) * float(cfg.bench.pretrain_share)))
        part = OmegaConf.create(OmegaConf.to_container(cfg, resolve=True))
        part.pretrain.steps = share
        set_threads(threads)
        try:
            t0 = time.perf_counter()
            stage.make(part)  # not kept: a share's clone is no one's start
            minutes_pretrain = (time.perf_counter() - t0) * int(p.steps) / share / 60
        finally:
            set_threads(int(cfg.train.threads))
    elif init is not None:  # a clone file: made elsewhere, its teacher steps still in the budget
        pretrain_steps = int(load(str(init))["meta"].get("pretrain_env_steps", 0))
    ppo_steps = max(0, int(cfg.train.total_steps) - pretrain_steps)
    evals = ppo_steps // per_update // int(cfg.train.eval_every) if int(cfg.train.eval_every) else 0
    minutes_ppo = ppo_steps / ppo_rate / 60 + evals * periodic_s / 60
    return {"minutes_to_shipped_agent": round(minutes_pretrain + minutes_ppo, 1),
            "minutes_pretrain": round(minutes_pretrain, 1), "minutes_ppo": round(minutes_ppo, 1),
            "pipeline_env_steps": int(cfg.train.total_steps), "pretrain_env_steps": pretrain_steps,
            "pretrain_threads": threads, "periodic_eval_s": round(periodic_s, 2)}


def _side_by_side(cfg, updates: int, jobs: int = 2) -> list[float]:
    """env-steps/s of ``jobs`` training processes with ``train.threads=1`` (torch and
    numba), seeds ``seed``, ``seed + 1``, ..., whose timed updates start together after
    each one's warm-up: what ``hydra/launcher=parallel train.threads=1`` gets per job."""
    import multiprocessing as mp
    import queue

    ctx = mp.get_context("spawn")  # fork after torch has started its threads is unsafe
    plain = OmegaConf.to_container(cfg, resolve=True)  # a plain dict pickles into a spawned process
    plain["train"]["threads"] = 1
    barrier, results = ctx.Barrier(jobs), ctx.Queue()
    procs = [ctx.Process(target=_side_by_side_job, args=(plain, i, updates, barrier, results), daemon=True)
             for i in range(jobs)]
    for p in procs:
        p.start()
    rates: dict[int, float] = {}
    try:
        while len(rates) < jobs:
            try:
                index, rate, error = results.get(timeout=5.0)
            except queue.Empty:  # a job killed outright (e.g. out of memory) never reports
                dead = [p.exitcode for p in procs if p.exitcode not in (None, 0)]
                if dead:
                    raise RuntimeError(f"bench train: a side-by-side job died (exit code {dead[0]})") from None
                continue
            if error is not None:
                raise RuntimeError(f"bench train: side-by-side job {index} failed: {error}")
            rates[index] = rate
    finally:
        barrier.abort()  # releases a job still waiting for a partner that failed (no-op once all passed)
        for p in procs:
            p.join(timeout=30)
            if p.is_alive():
                p.terminate()
    return [rates[i] for i in range(jobs)]


def _side_by_side_job(plain: dict, index: int, updates: int, barrier, results) -> None:
    """One side-by-side process: warm-up update, wait for the others, time ``updates`` updates."""
    import tempfile
    from pathlib import Path

    from mosab.runinfo import seed_everything
    from mosab.train.ppo import Trainer

    try:
        cfg = OmegaConf.create(plain)
        cfg.seed = int(cfg.seed) + index  # like a study's seeds: not the same episodes twice
        seed_everything(int(cfg.seed))
        with tempfile.TemporaryDirectory() as tmp:
            trainer = Trainer(cfg, Path(tmp))  # sets torch and numba to train.threads = 1
            train_update(trainer)  # warm-up (numba caches, allocator)
            barrier.wait()
            wall, _ = time_train_updates(trainer, updates)
        results.put((index, trainer.task.num_envs * int(cfg.train.rollout_steps) * updates / wall, None))
    except BaseException as err:  # report it (before the partner's broken barrier) instead of a silent exit
        results.put((index, None, f"{type(err).__name__}: {err}"))
        barrier.abort()


def bench_predictor(cfg) -> dict:
    """The direction label's predictability on fixed datasets (:mod:`mosab.eval.predictor`)."""
    from mosab.eval.predictor import run

    return run(cfg)


def bench_adaptation(cfg) -> dict:
    """A checkpoint's success with its weights frozen against training on (:mod:`mosab.train.adaptation`)."""
    from mosab.train.adaptation import measure

    return measure(cfg)


def bench_fuzz(cfg) -> dict:
    """Random rollouts in every scene source (procedural train and test, the iGibson
    floor plans when present, and the config's ``scenes``, what a run trains on: a mix's
    scenes of every size in one world) with the world's invariants checked (:mod:`mosab.fuzz`):
    ``bench.steps`` env steps in all, ``world.num_envs`` envs per source."""
    from mosab.errors import SceneError
    from mosab.fuzz import fuzz
    from mosab.sim.sources import IGibsonSource, ProceduralSource, make_source
    from mosab.sim.world import WorldConfig

    world = WorldConfig.from_dict(OmegaConf.to_container(cfg.world, resolve=True))
    sources = {f"procedural-{split}": ProceduralSource(split, num_scenes=1000, base_seed=int(cfg.seed),
                                                       cell_m=world.cell_m, robot_radius_m=world.robot.radius_m)
               for split in ("train", "test")}
    try:
        sources["igibson-train"] = IGibsonSource(cell_m=world.cell_m)
    except SceneError:  # ../shared is optional
        pass
    sources[f"config-{cfg.scenes.source}-{cfg.scenes.split}"] = make_source(cfg.scenes, world.cell_m,
                                                                            world.robot.radius_m)
    t0 = time.perf_counter()
    out = fuzz(sources, int(cfg.bench.steps), world, seed=int(cfg.seed))
    wall = time.perf_counter() - t0
    out.update(wall_s=round(wall, 1), env_steps_per_s=round(out["steps"] / wall, 1))
    return out
