"""Pre-training as a stage of the pipeline: the clone's cache key, its budget accounting, its
reproducibility, `model.init=pretrain` end to end and a clone for every head."""
from __future__ import annotations

import json
import math

import numpy as np
import pandas as pd
import pytest
import torch
from hydra import compose, initialize_config_module

from conftest import run_mosab
from mosab.agents.checkpoint_io import write_init
from mosab.errors import ConfigError
from mosab.guard import check_types
from mosab.pretrain import data as teacher_data, stage as pretrain
from mosab.train.ppo import Trainer

TINY = ("pretrain.steps=48", "pretrain.epochs=1", "pretrain.num_envs=4")  # 192 teacher env steps
WALL = ["sps", "time_collect_s", "time_update_s", "rss_mb"]  # and memory


def config(*overrides: str):
    with initialize_config_module("mosab.conf", version_base="1.3"):
        return compose("config", overrides=["command=train", "preset=smoke", *overrides])


def test_the_key_changes_with_what_decides_the_clone_and_not_with_the_rest():
    base = pretrain.key(config())
    same = [("arm=other",), ("train.lr=1e-3",), ("curriculum=constant",), ("grad_stop=always",), ("world.num_envs=8",),
            ("train.head_augment=mirror",), ("model.head.weight=0.5",), ("model.init=pretrain",), ("pretrain.out=x.pt",),
            ("pretrain.cache=/elsewhere",), ("train.total_steps=99999",), ("eval.num_scenes=7",)]
    for overrides in same:
        assert pretrain.key(config(*overrides)) == base, overrides
    assert pretrain.key(config("seed=5", "pretrain.seed=0")) == base  # a fixed pretrain.seed: one clone for all seeds
    changed = [("seed=1",), ("pretrain.steps=100",), ("pretrain.augment=none",), ("pretrain.teacher=oracle",),
               ("pretrain.actor_min_linear=0.2",), ("obs.coarse_px=40",), ("model.hidden=32",), ("head=goal_polar",),
               ("+ablation=no_target_hint",), ("+train.task.k_max=2",), ("world.geodesic.label=grid",),
               ("scenes.num_scenes=3",), ("task.reward_found=5",), ("model.action.log_std_init=-2",)]
    keys = {overrides: pretrain.key(config(*overrides)) for overrides in changed}
    assert base not in keys.values() and len(set(keys.values())) == len(changed)
    # arms that differ only in PPO's settings and where they start from share one clone
    shared = {pretrain.key(config(f"+ablation={a}"))
              for a in ("ours", "lr_constant", "no_head_symmetries", "no_grad_flow", "committed_clone", "pure_rl")}
    assert len(shared) == 1


def _clone_file(tmp_path, env_steps: int):
    path = tmp_path / "clone.pt"
    write_init(path, Trainer(config(), tmp_path / "maker").model, {"pretrain_env_steps": env_steps}, actor=True)
    return path


def test_ppo_trains_on_what_the_pretraining_leaves_of_the_budget(tmp_path):
    path = _clone_file(tmp_path, 1000)
    per_update = 4 * 32  # the smoke preset's envs x rollout steps

    def train(total: int) -> dict:
        return Trainer(config(f"model.init={path}", "train.eval_every=0", "train.lr_schedule=linear",
                              f"train.total_steps={total}"), tmp_path / "run").train()

    summary = train(1000 + 3 * per_update + 100)
    assert summary["updates"] == 3 and summary["env_steps"] == 3 * per_update
    assert summary["pretrain_env_steps"] == 1000 and summary["pretrain_init"] == str(path)
    assert summary["pretrain_cached"] and summary["pretrain_wall_s"] == 0.0
    lr = pd.read_csv(tmp_path / "run" / "metrics.csv")["lr"].to_numpy()  # annealed to 0 at the end of the budget
    assert np.allclose(lr, float(config().train.lr) * (1 - np.arange(3) * per_update / (3 * per_update + 100)),
                       rtol=0, atol=5e-7)  # the log keeps 6 decimals
    more = train(1000 + 5 * per_update)  # resumed with a larger budget, the pre-training still counted
    assert more["updates"] == 5 and more["env_steps"] == 5 * per_update
    with pytest.raises(ConfigError, match=r"train.total_steps=1100 leaves 100 env steps for PPO after the "
                                          r"pre-training's 1000, below one rollout \(128\); set train.total_steps >= 1128"):
        Trainer(config(f"model.init={path}", "train.total_steps=1100"), tmp_path / "small").train()


def test_a_clone_made_twice_with_one_seed_is_the_same_and_leaves_the_global_rngs_alone():
    cfg = config(*TINY)
    torch.manual_seed(3)
    np.random.seed(3)
    expected = torch.rand(3), np.random.rand(3)
    torch.manual_seed(3)
    np.random.seed(3)
    first, meta = pretrain.make(cfg)
    assert torch.equal(torch.rand(3), expected[0]) and np.array_equal(np.random.rand(3), expected[1])
    second, _ = pretrain.make(cfg)
    other, _ = pretrain.make(config(*TINY, "pretrain.seed=1"))
    for name in ("encoder", "head", "actor"):
        a, b, c = (getattr(m, name).state_dict() for m in (first, second, other))
        assert all(torch.equal(a[k], b[k]) for k in a), name
        assert not all(torch.equal(a[k], c[k]) for k in a), name
    assert meta["pretrain_env_steps"] == 192 and meta["samples"] == 96 and meta["head"] == "waypoint_bins"


def test_model_init_pretrain_makes_the_clone_once_and_a_second_run_finds_it(tmp_path):
    common = ("train", "preset=smoke", "model.init=pretrain", *TINY, f"pretrain.cache={tmp_path}/cache",
              "train.total_steps=448", "train.eval_every=0", "eval.after_train=false")
    runs = {}
    for name in ("first", "second"):
        res = run_mosab(*common, f"hydra.run.dir={tmp_path}/{name}", cwd=tmp_path)
        assert res.returncode == 0, res.stderr[-3000:]
        runs[name] = json.loads((tmp_path / name / "train_summary.json").read_text())
    first, second = runs["first"], runs["second"]
    assert not first["pretrain_cached"] and first["pretrain_wall_s"] > 0 and second["pretrain_cached"]
    assert second["pretrain_wall_s"] == 0.0 and second["pretrain_clone_wall_s"] == first["pretrain_clone_wall_s"] > 0
    assert first["pretrain_key"] == second["pretrain_key"] and first["pretrain_init"] == second["pretrain_init"]
    assert [p.name for p in (tmp_path / "cache").iterdir()] == [f"{first['pretrain_key']}.pt"]
    assert first["pretrain_env_steps"] == 192 and first["updates"] == (448 - 192) // 128 == second["updates"]
    a, b = (pd.read_csv(tmp_path / name / "metrics.csv").drop(columns=WALL) for name in runs)
    pd.testing.assert_frame_equal(a, b)  # the cached clone starts the same run
    # a later sitting finds the clone in the cache, but the run made it: its summary says so
    res = run_mosab("resume", str(tmp_path / "first"), "train.total_steps=576", cwd=tmp_path)
    assert res.returncode == 0, res.stderr[-3000:]
    resumed = json.loads((tmp_path / "first" / "train_summary.json").read_text())
    assert resumed["updates"] == first["updates"] + 1
    assert {k: resumed[k] for k in first if k.startswith("pretrain")} == {k: first[k] for k in first if k.startswith("pretrain")}
    res = run_mosab("pretrain", "preset=smoke", *TINY, f"pretrain.cache={tmp_path}/cache", f"pretrain.out={tmp_path}/c.pt",
                    f"hydra.run.dir={tmp_path}/pre", cwd=tmp_path)
    assert res.returncode == 0, res.stderr[-3000:]
    line = json.loads(res.stdout.strip().splitlines()[-1])
    assert line == {"path": first["pretrain_init"], "key": first["pretrain_key"], "env_steps": 192,
                    "minutes": round(first["pretrain_clone_wall_s"] / 60, 2), "cached": True}
    assert (tmp_path / "c.pt").read_bytes() == (tmp_path / "cache" / f"{line['key']}.pt").read_bytes()


def test_a_map_only_clone_is_the_encoder_and_the_actor(tmp_path):
    cfg = config("+ablation=map_only", *TINY, "pretrain.actor_min_linear=0", f"pretrain.cache={tmp_path}")
    start = Trainer(config("+ablation=map_only"), tmp_path / "fresh").model
    made = pretrain.clone(cfg)
    st = torch.load(made["path"], weights_only=True)
    assert set(st) == {"encoder", "actor", "meta"} and st["meta"]["head"] == "none"
    assert not all(torch.equal(v, st["actor"][k]) for k, v in start.actor.state_dict().items())  # it learnt
    tr = Trainer(config("+ablation=map_only", f"model.init={made['path']}"), tmp_path / "run")
    for part in ("encoder", "actor"):
        assert all(torch.equal(v, st[part][k]) for k, v in getattr(tr.model, part).state_dict().items()), part
    with pytest.raises(ConfigError, match="the file holds no head, the configured model has one"):
        Trainer(config(f"model.init={made['path']}"), tmp_path / "with_head")
    with pytest.raises(ConfigError, match="with head=none the clone is the encoder and the actor"):
        check_types(config("+ablation=map_only", "pretrain.actor_weight=0", "model.init=pretrain"))  # at job start


def test_a_goal_polar_clone_learns_the_closest_targets_angle_and_distance(tmp_path):
    cfg = config("+ablation=goal_prediction", *TINY, "pretrain.epochs=6")
    ev = pretrain.stage_config(cfg)
    data = teacher_data.for_model(teacher_data.collect(ev, 48, 2, 0, "sgolam", 0.3), ev, ev.model)
    assert data.goal_angle.dtype == np.float32 and np.all(np.abs(data.goal_angle) <= math.pi)
    assert np.all(data.goal_dist >= 0) and data.goal_dist.max() > 0

    def head_loss(model) -> float:
        net = teacher_data.Net(model).eval()
        b = next(teacher_data.batches(data, np.arange(len(data)), len(data), False))
        with torch.no_grad():
            return float(model.head.loss(net(b["coarse_map"], b["fine_map"], b["state"]), b).mean())

    before = Trainer(config("+ablation=goal_prediction"), tmp_path / "fresh").model
    path = tmp_path / "goal.pt"
    model, meta = pretrain.make(cfg)
    write_init(path, model, meta, actor=True)
    assert head_loss(model) < 0.8 * head_loss(before)
    tr = Trainer(config("+ablation=goal_prediction", f"model.init={path}"), tmp_path / "run")
    assert all(torch.equal(v, model.head.state_dict()[k]) for k, v in tr.model.head.state_dict().items())


def test_the_augmented_sample_keeps_its_goal_angle_and_command_in_its_own_view():
    """Each sample mirrored and / or turned as the crops show: the goal angle negated by the mirror and
    turned a quarter per quarter turn, the command's turn mirrored, and only unturned commands held."""
    from tensordict import TensorDict

    from mosab.agents.mirror import mirror_maps, rotate_maps

    n, rng = 64, np.random.default_rng(0)
    coarse = torch.from_numpy(rng.random((n, 3, 8, 8), np.float32))
    angle = torch.from_numpy(rng.uniform(-3, 3, n).astype(np.float32))
    action = torch.from_numpy(rng.uniform(-1, 1, (n, 2)).astype(np.float32))
    batch = TensorDict({"coarse_map": coarse, "fine_map": coarse[:, :, :6, :6].clone(), "state": torch.zeros(n, 217),
                        "waypoint_bin": torch.zeros(n, dtype=torch.long), "goal_angle": angle,
                        "goal_dist": torch.ones(n), "action": action, "index": torch.arange(n)}, batch_size=[n])
    out, holds = teacher_data._augmented(batch, (12, 16, 6), "mirror_rot90", torch.Generator().manual_seed(0))
    views = [(f, q) for f in (False, True) for q in range(4)]
    kinds = set()
    for i in range(n):
        f, q = next((f, q) for f, q in views
                    if torch.equal(rotate_maps(mirror_maps(coarse[i]) if f else coarse[i], q), out["coarse_map"][i]))
        kinds.add((f, q))
        want = (-angle[i] if f else angle[i]) + q * math.pi / 2
        assert math.isclose(math.cos(out["goal_angle"][i]), math.cos(want), abs_tol=1e-5)
        assert math.isclose(math.sin(out["goal_angle"][i]), math.sin(want), abs_tol=1e-5)
        assert float(out["action"][i, 1]) == float(-action[i, 1] if f else action[i, 1]) and bool(holds[i]) == (q == 0)
    assert len(kinds) == 8 and torch.equal(out["index"], batch["index"])
