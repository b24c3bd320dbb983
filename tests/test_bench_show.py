"""`mosab bench world` output contract and the world tour (`make run`)."""
from __future__ import annotations

import importlib.util
import json
import statistics

import numpy as np

import pytest
from conftest import config_error, run_mosab

needs_sb3 = pytest.mark.skipif(importlib.util.find_spec("stable_baselines3") is None,
                               reason="stable-baselines3 (the sb3 extra) not installed")


def test_bench_world_ends_with_one_json_line(tmp_path):
    res = run_mosab("bench", "world", "bench.steps=50", "bench.repeats=3", "bench.num_envs=[1,16]",
                    f"hydra.run.dir={tmp_path}/run", cwd=tmp_path)
    assert res.returncode == 0, res.stderr
    result = json.loads(res.stdout.strip().splitlines()[-1])
    assert result["what"] == "world" and result["num_envs"] == 16
    assert result["env_steps_per_s"] > 0 and set(result["env_steps_per_s_by_num_envs"]) == {"1", "16"}
    for n, spread in result["env_steps_per_s_spread_by_num_envs"].items():  # the noise over the 3 repeats
        assert spread["min"] <= spread["median"] == result["env_steps_per_s_by_num_envs"][n] <= spread["max"]
    for key in ("apartment_gen_s_median", "geodesic_field_ms_700", "igibson_load_s_median"):
        assert key in result
    assert json.loads((tmp_path / "run" / "bench.json").read_text()) == result


def test_world_tour_writes_pictures_and_a_page(tmp_path):
    out = tmp_path / "world"
    res = run_mosab("show", "world", "show.scenes=1", "show.steps=60", "bench.num_envs=[16]", f"show.out={out}",
                    f"hydra.run.dir={tmp_path}/run", cwd=tmp_path)
    assert res.returncode == 0, res.stderr
    page = (out / "README.md").read_text()
    pngs = sorted(out.glob("*.png"))
    assert len(pngs) >= 3 and all(p.stat().st_size > 1000 for p in pngs)
    for png in pngs:
        assert f"]({png.name})" in page
    assert "env-steps/s" in page and "procedural-test-0000" in page


def test_bench_env_contract_for_presets(tmp_path):
    for preset, sizes in (("cpu", (64, 48)), ("smoke", (32, 24))):
        res = run_mosab("bench", "env", f"preset={preset}", "bench.steps=30", "bench.repeats=1",
                        f"hydra.run.dir={tmp_path}/{preset}", cwd=tmp_path)
        assert res.returncode == 0, res.stderr
        result = json.loads(res.stdout.strip().splitlines()[-1])
        assert result["what"] == "env" and (result["coarse_px"], result["fine_px"]) == sizes
        assert result["env_steps_per_s"] > 0 and result["num_envs"] >= 1 and result["reset_ms_median"] > 0
        spread = result["env_steps_per_s_spread"]
        assert spread["min"] <= spread["median"] == result["env_steps_per_s"] <= spread["max"]


def test_bench_train_contract(tmp_path):
    # the method's arm, its PPO from fresh weights: the pre-training is left out (nothing is cloned)
    res = run_mosab("bench", "train", "preset=smoke", "bench.updates=1", "bench.profile=true",
                    f"hydra.run.dir={tmp_path}/run", cwd=tmp_path, env={"MOSAB_CACHE": str(tmp_path / "cache")})
    assert res.returncode == 0, res.stderr
    result = json.loads(res.stdout.strip().splitlines()[-1])
    assert result["what"] == "train" and result["arm"] == "ours" and result["env_steps_per_s"] > 0
    assert not (tmp_path / "cache").exists()
    table = (tmp_path / "run" / "profile.txt").read_text()  # where one update's time goes, by operator
    assert result["profile"] == str(tmp_path / "run" / "profile.txt") and "aten::convolution" in table
    shares = [result[f"share_{k}"] for k in ("env", "forward", "update")]
    assert all(0 < s < 1 for s in shares) and sum(shares) <= 1.0 + 1e-6
    # two 1-thread training processes side by side (bench.side_by_side, on by default)
    side = result["side_by_side_env_steps_per_s"]
    assert len(side) == 2 and all(r > 0 for r in side)
    assert result["aggregate_env_steps_per_s"] == pytest.approx(sum(side), abs=0.11)
    # the update's arithmetic and the rate it runs at, against a matmul's
    assert result["update_gflop"] > 0 and result["matmul_gflop_per_s"] > 0
    assert result["update_gflop_per_s"] == pytest.approx(result["update_gflop"] / result["update_s"], rel=0.05)
    assert result["update_peak_frac"] == pytest.approx(result["update_gflop_per_s"] / result["matmul_gflop_per_s"],
                                                       rel=0.05)
    # the time to a shipped agent: the pre-training's timed share, then PPO on the rest of the budget
    assert result["pipeline_env_steps"] == 704 and result["pretrain_env_steps"] == 192  # the smoke preset's
    assert result["minutes_pretrain"] > 0 and result["minutes_ppo"] > 0
    assert result["minutes_to_shipped_agent"] == pytest.approx(result["minutes_pretrain"] + result["minutes_ppo"], abs=0.11)
    assert "bench.pretrain_share must be in (0, 1]" in config_error("bench.pretrain_share=0", command="bench")


def test_count_flops_matches_a_hand_counted_conv_and_linear():
    """The update's FLOP count: a conv's forward is 2 * out pixels * k * k * c_in * c_out, its
    backward twice that (input and weight gradients), a linear layer's likewise."""
    import torch

    from mosab.bench import count_flops

    conv, lin = torch.nn.Conv2d(3, 8, 4, stride=2), torch.nn.Linear(8 * 7 * 7, 5)
    x = torch.randn(2, 3, 16, 16, requires_grad=True)
    fwd = 2 * (2 * 7 * 7) * (4 * 4 * 3) * 8 + 2 * 2 * (8 * 7 * 7) * 5
    assert count_flops(lambda: lin(conv(x).flatten(1))) == fwd
    assert count_flops(lambda: lin(conv(x).flatten(1)).sum().backward()) == 3 * fwd


@needs_sb3
def test_bench_sb3_contract(tmp_path):
    """SB3's PPO vs mosab's trainer, alternating, on a tiny budget; VecEnv chosen by the probe."""
    res = run_mosab("bench", "sb3", "preset=smoke", "world.num_envs=2", "train.rollout_steps=16", "bench.updates=1",
                    "bench.repeats=2", f"hydra.run.dir={tmp_path}/run", cwd=tmp_path)
    assert res.returncode == 0, res.stderr
    lines = res.stdout.strip().splitlines()
    assert sum(line.startswith("pair ") for line in lines) == 2
    result = json.loads(lines[-1])
    assert result["what"] == "sb3" and result["sb3_vec_env"] in ("dummy", "subproc")
    assert set(result["sb3_vec_probe_env_steps_per_s"]) == {"dummy", "subproc"}
    assert (result["num_envs"], result["rollout_steps"], result["minibatch"], result["epochs"]) == (2, 16, 64, 2)
    mosab_by, sb3_by = result["mosab_env_steps_per_s_by_pair"], result["sb3_env_steps_per_s_by_pair"]
    assert len(mosab_by) == len(sb3_by) == len(result["ratios"]) == 2
    assert all(v > 0 for v in [*mosab_by, *sb3_by, result["mosab_env_steps_per_s"], result["sb3_env_steps_per_s"]])
    assert result["mosab_env_steps_per_s"] == pytest.approx(statistics.median(mosab_by), abs=0.11)
    assert result["sb3_env_steps_per_s"] == pytest.approx(statistics.median(sb3_by), abs=0.11)
    # documented: each pair's ratio is mosab/sb3 of that pair, ratio_median their median
    for ratio, a, b in zip(result["ratios"], mosab_by, sb3_by):
        assert ratio == pytest.approx(a / b, rel=0.01, abs=0.002)
    assert result["ratio_median"] == pytest.approx(statistics.median(result["ratios"]), abs=0.002)
    # each side's update share, and the ceiling a free rollout would give: never below the ratio itself
    assert 0 < result["mosab_share_update"] < 1 and 0 < result["sb3_share_update"] < 1
    assert result["ratio_ceiling_free_rollout"] >= result["ratio_median"]
    assert json.loads((tmp_path / "run" / "bench.json").read_text()) == result


@needs_sb3
def test_bench_sb3_uses_mosabs_encoder_and_widths():
    from hydra import compose, initialize_config_module
    from stable_baselines3.common.vec_env import DummyVecEnv
    from torch import nn

    from mosab.agents.policy import build_model
    from mosab.bench_sb3 import _env_args, _make_env, _sb3_ppo
    from mosab.task.core import build_task

    with initialize_config_module("mosab.conf", version_base="1.3"):
        cfg = compose("config", overrides=["command=bench", "what=sb3", "preset=smoke", "world.num_envs=1",
                                           "train.minibatch=32"])
    model = _sb3_ppo(cfg, DummyVecEnv([lambda: _make_env(_env_args(cfg))]))
    task = build_task(cfg)
    ours = build_model(cfg, task.observe(), task.num_bins, task.task_cfg.history, task.task_cfg.num_categories)
    shapes = lambda m: [tuple(p.shape) for p in m.parameters()]
    extractor = model.policy.features_extractor
    assert shapes(extractor.encoder) == shapes(ours.encoder)
    assert extractor.features_dim == ours.encoder.module.out_dim + task.observe()["state"].shape[1]
    for net in (model.policy.mlp_extractor.policy_net, model.policy.mlp_extractor.value_net):
        linears = [m for m in net if isinstance(m, nn.Linear)]
        assert [lin.out_features for lin in linears] == [int(cfg.model.hidden)] * 2
        assert all(isinstance(m, nn.Tanh) for m in net if not isinstance(m, nn.Linear))
    assert (model.n_steps, model.batch_size, model.n_epochs) == (32, 32, 2)


def test_bench_sb3_without_stable_baselines3_is_a_config_error(monkeypatch):
    import sys

    from mosab.bench_sb3 import _require_sb3
    from mosab.errors import ConfigError

    monkeypatch.setitem(sys.modules, "stable_baselines3", None)  # import now raises ImportError
    with pytest.raises(ConfigError, match=r"pip install -e \"\.\[sb3\]\""):
        _require_sb3()


def test_bench_predictor_contract(tmp_path):
    """Datasets from SGoLAM rollouts; variants A-D and a clone's (P) scored on unseen apartments
    (tiny budget); the bench writes no clone, it reads the one `mosab pretrain` keeps."""
    run_dir, cache = tmp_path / "train", f"pretrain.cache={tmp_path}/clones"
    res = run_mosab("train", "preset=smoke", "eval.after_train=false", "train.eval_every=0", "train.head_augment=rot90",
                    f"hydra.run.dir={run_dir}", cwd=tmp_path)
    assert res.returncode == 0, res.stderr
    bench = ("bench", "predictor", "preset=smoke", "bench.predictor.budget=tiny", "model.init=pretrain", cache)
    missing = run_mosab(*bench, f"hydra.run.dir={tmp_path}/none", cwd=tmp_path)
    assert missing.returncode == 2 and "holds no clone of this config" in missing.stderr
    res = run_mosab("pretrain", "preset=smoke", "pretrain.steps=48", "pretrain.epochs=1", "pretrain.actor_min_linear=0",
                    cache, f"pretrain.out={tmp_path}/init.pt", f"hydra.run.dir={tmp_path}/pre", cwd=tmp_path)
    assert res.returncode == 0, res.stderr
    clone = json.loads(res.stdout.strip().splitlines()[-1])["path"]
    before = sorted(p for p in tmp_path.rglob("*") if p.relative_to(tmp_path).parts[0] != "run")
    res = run_mosab(*bench, "pretrain.steps=48", "pretrain.epochs=1", "pretrain.actor_min_linear=0",
                    f"checkpoint={run_dir}", "bench.predictor.actor_weight=1.0", f"hydra.run.dir={tmp_path}/run",
                    cwd=tmp_path)
    assert res.returncode == 0, res.stderr
    assert sorted(p for p in tmp_path.rglob("*") if p.relative_to(tmp_path).parts[0] != "run") == before
    result = json.loads(res.stdout.strip().splitlines()[-1])
    assert result["clone"] == clone and "saved" not in result
    assert result["what"] == "predictor" and result["behaviour"] == "sgolam" and result["label"] == "sight"
    assert result["train_samples"] > 0 and result["test_samples"] > 0
    for variant in ("A_scratch", "B_frozen_encoder", "C_checkpoint_head", "D_majority", "D_mapped_bearing", "D_target_path",
                    "P_clone_head"):
        for key in ("top1", "within1", "top1_target_mapped", "top1_target_unmapped"):
            value = result[f"{variant}_{key}"]
            assert value != value or 0.0 <= value <= 1.0  # NaN only when no test sample is of that kind
        assert result[f"{variant}_top1"] <= result[f"{variant}_within1"]
    assert result["top1_unseen_apartments"] == result["A_scratch_top1"]
    # its head learnt quarter turns in PPO: also read over the 4 turns of each sample
    assert 0.0 <= result["C_checkpoint_head_symmetric_top1"] <= 1.0 and "A_scratch_symmetric_top1" not in result
    for key in ("top1_target_mapped", "top1_target_unmapped"):
        assert key in result
    assert result["actor_weight"] == 1.0
    for actor in ("A_actor", "C_checkpoint_actor", "P_clone_actor"):  # the clones' and the checkpoint's commands
        assert result[f"{actor}_mse"] >= 0 and result[f"{actor}_mse_mean_command"] >= 0
        turn = result[f"{actor}_turn_agree"]
        assert turn != turn or 0.0 <= turn <= 1.0
    _check_model_init(tmp_path / "init.pt", tmp_path)
    # the bearing baseline is exact on mapped targets in straight-line reach, never worse than the majority bin there
    if result["test_target_mapped_frac"] > 0:
        assert result["D_mapped_bearing_top1_target_mapped"] >= result["D_majority_top1_target_mapped"]
        if result["train_target_mapped_frac"] > 0:  # the capacity variant: trained on mapped samples only
            assert 0.0 <= result["A_mapped_only_top1_target_mapped"] <= result["A_mapped_only_within1_target_mapped"] <= 1


def test_bench_predictor_rejects_an_unknown_behaviour(tmp_path):
    res = run_mosab("bench", "predictor", "preset=smoke", "bench.predictor.behaviour=nobody",
                    f"hydra.run.dir={tmp_path}/run", cwd=tmp_path)
    assert res.returncode == 2 and "bench.predictor.behaviour must be one of" in res.stderr


def _check_model_init(path, tmp_path):
    """model.init loads a clone's encoder, head and actor into a new trainer; a mismatching model is refused."""
    import torch
    from hydra import compose, initialize_config_module

    from mosab.errors import ConfigError
    from mosab.train.ppo import Trainer

    def config(*overrides):
        with initialize_config_module("mosab.conf", version_base="1.3"):
            return compose("config", overrides=["command=train", "preset=smoke", *overrides])

    saved = torch.load(path, weights_only=True)
    tr = Trainer(config(f"model.init={path}"), tmp_path / "a")
    assert tr.pretrain_env_steps == torch.load(path, weights_only=True)["meta"]["pretrain_env_steps"] > 0
    for k, v in tr.model.encoder.state_dict().items():
        assert torch.equal(v, saved["encoder"][k]), k
    for k, v in tr.model.actor.state_dict().items():  # the behaviour clone
        assert torch.equal(v, saved["actor"][k]), k
    fresh = Trainer(config("model.init=null"), tmp_path / "b")
    assert fresh.pretrain_env_steps == 0
    assert not all(torch.equal(v, saved["head"][k]) for k, v in fresh.model.head.state_dict().items())
    with pytest.raises(ConfigError, match="does not match"):
        Trainer(config(f"model.init={path}", "obs.coarse_px=40"), tmp_path / "c")
    with pytest.raises(ConfigError, match="not found"):
        Trainer(config(f"model.init={tmp_path}/missing.pt"), tmp_path / "d")


def test_bench_predictor_cache_reads_back_the_same_data_and_symmetries_train(tmp_path):
    """A second run with the same cache rolls nothing and scores the same datasets."""
    common = ("bench", "predictor", "preset=smoke", "bench.predictor.budget=tiny", f"bench.predictor.cache={tmp_path}/c",
              "model.init=null")  # no clone to read: this test stands alone
    first = run_mosab(*common, f"hydra.run.dir={tmp_path}/a", cwd=tmp_path)
    assert first.returncode == 0, first.stderr
    cached = sorted(p.name for p in (tmp_path / "c").iterdir())
    assert len(cached) == 2 and cached[0].startswith("test-") and cached[1].startswith("train-")
    second = run_mosab(*common, "bench.predictor.augment=mirror_rot90", f"hydra.run.dir={tmp_path}/b", cwd=tmp_path)
    assert second.returncode == 0, second.stderr
    a, b = (json.loads(r.stdout.strip().splitlines()[-1]) for r in (first, second))
    assert b["augment"] == "mirror_rot90" and b["collect_s"] < a["collect_s"]
    # the symmetric readout is scored beside A's own where A trained on symmetries
    assert "A_scratch_symmetric_top1" not in a and 0 <= b["A_scratch_symmetric_top1_target_unmapped"] <= 1
    for key in ("train_samples", "test_samples", "test_target_mapped_frac", "D_majority_top1", "D_mapped_bearing_top1"):
        assert a[key] == b[key]
    assert sorted(p.name for p in (tmp_path / "c").iterdir()) == cached
    # a head without the target slot: the same cached datasets, the slot left out of their states
    third = run_mosab(*common, "+ablation=no_target_hint", f"hydra.run.dir={tmp_path}/f", cwd=tmp_path)
    assert third.returncode == 0, third.stderr
    f = json.loads(third.stdout.strip().splitlines()[-1])
    assert f["D_majority_top1"] == a["D_majority_top1"] and f["collect_s"] < a["collect_s"]
    assert sorted(p.name for p in (tmp_path / "c").iterdir()) == cached
    bad = run_mosab(*common, "bench.predictor.augment=rotate", f"hydra.run.dir={tmp_path}/x", cwd=tmp_path)
    assert bad.returncode == 2 and "bench.predictor.augment must be one of" in bad.stderr


def test_bench_adaptation_frozen_and_live(tmp_path):
    """The same fresh episodes with the weights frozen and trained on; with lr 0 the two runs agree."""
    run_dir = tmp_path / "train"
    res = run_mosab("train", "preset=smoke", "eval.after_train=false", "train.eval_every=0", f"hydra.run.dir={run_dir}",
                    cwd=tmp_path)
    assert res.returncode == 0, res.stderr
    results = {}
    for lr in ("0", "null"):  # lr 0 also leaves the head's labels out of the live updates
        res = run_mosab("bench", "adaptation", "preset=smoke", f"checkpoint={run_dir}", f"bench.adaptation.lr={lr}",
                        f"bench.adaptation.head_weight={lr}", f"hydra.run.dir={tmp_path}/run{lr}", cwd=tmp_path)
        assert res.returncode == 0, res.stderr
        results[lr] = r = json.loads(res.stdout.strip().splitlines()[-1])
        assert r["what"] == "adaptation" and r["episodes_pred"] + r["episodes_gt"] == r["num_envs"] == 4
        assert r["updates"] >= 1 and r["rollout_steps"] == 32
        for key in ("frozen_success_pred", "frozen_success_gt", "live_success_pred", "live_success_gt"):
            assert r[key] != r[key] or 0.0 <= r[key] <= 1.0  # NaN only when no episode is of that kind
    still = results["0"]
    assert still["lr"] == 0.0 and still["head_weight"] == 0.0 and results["null"]["head_weight"] == 0.1
    for kind in ("pred", "gt"):  # updates at lr 0 change nothing, and the action noise is the same
        a, b = still[f"frozen_success_{kind}"], still[f"live_success_{kind}"]
        assert a == b or (a != a and b != b)
    assert results["null"]["lr"] > 0 and results["null"]["episodes_pred"] == still["episodes_pred"]


def test_bench_adaptation_needs_a_checkpoint(tmp_path):
    res = run_mosab("bench", "adaptation", "preset=smoke", f"hydra.run.dir={tmp_path}/run", cwd=tmp_path)
    assert res.returncode == 2 and "needs checkpoint=" in res.stderr


def test_relabelled_rollouts_follow_the_checkpoint_and_record_the_behaviours_commands(tmp_path):
    """DAgger's data: the checkpoint drives (the states are those of its own rollouts), the
    behaviour only labels them (its command where both start from the same state); the clone
    learns from both parts, each laid out for the model (here with the target slot)."""
    from hydra import compose, initialize_config_module

    from mosab.eval import predictor
    from mosab.pretrain import data as teacher_data

    run_dir, hint = tmp_path / "train", "model.target_hint=true"
    res = run_mosab("train", "preset=smoke", hint, "eval.after_train=false", "train.eval_every=0",
                    f"hydra.run.dir={run_dir}", cwd=tmp_path)
    assert res.returncode == 0, res.stderr
    with initialize_config_module("mosab.conf", version_base="1.3"):
        cfg = compose("config", overrides=["command=bench", "preset=smoke", hint, "bench.predictor.behaviour=oracle",
                                           f"checkpoint={run_dir}"])
    own = teacher_data.rollouts(cfg, 24, 1, 0, "oracle", 0.0)  # the oracle drives
    driven = teacher_data.rollouts(cfg, 24, 1, 0, "checkpoint", 0.0)  # the checkpoint drives
    relabelled = teacher_data.rollouts(cfg, 24, 1, 0, "oracle", 0.0, driver=str(run_dir))
    n = int(cfg.world.num_envs)
    assert np.array_equal(relabelled.coarse, driven.coarse) and np.array_equal(relabelled.state, driven.state)
    assert not np.array_equal(relabelled.coarse, own.coarse)
    np.testing.assert_allclose(relabelled.action[:n], own.action[:n])  # the same first state: the oracle's command
    assert not np.allclose(relabelled.action, driven.action)
    common = ("bench", "predictor", "preset=smoke", hint, "bench.predictor.budget=tiny", f"bench.predictor.relabel={run_dir}")
    # the oracle labels: in 48 steps SGoLAM's commands are all its opening scan, which actor_min_linear leaves out
    res = run_mosab(*common, "bench.predictor.behaviour=oracle", "bench.predictor.actor_weight=1.0",
                    "bench.predictor.actor_min_linear=0.1", f"hydra.run.dir={tmp_path}/b", cwd=tmp_path)
    assert res.returncode == 0, res.stderr[-3000:]
    result = json.loads(res.stdout.strip().splitlines()[-1])
    assert 0 < result["A_actor_samples_frac"] <= 1
    tiny = predictor.BUDGETS["tiny"]
    assert result["relabel_env_steps"] == tiny[0] * n and result["train_env_steps"] == 2 * tiny[0] * n
    assert result["train_samples"] == 2 * tiny[0] // tiny[2] * n and 0 <= result["A_actor_turn_agree"] <= 1
    bad = run_mosab(*common, "bench.predictor.behaviour=random", f"hydra.run.dir={tmp_path}/x", cwd=tmp_path)
    assert bad.returncode == 2 and "bench.predictor.relabel labels a checkpoint's states" in bad.stderr
