"""The agent and its trainer: components, curricula, gradient stopping, checkpoints."""
from __future__ import annotations

import json
import re
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import torch
from hydra import compose, initialize_config_module

from conftest import run_mosab
from mosab import registry
from mosab.errors import ConfigError
from mosab.guard import check_types
from mosab.task.core import StateInputs
from mosab.train import checkpoint
from mosab.train.ppo import Trainer


def config(*overrides: str):
    with initialize_config_module("mosab.conf", version_base="1.3"):
        return compose("config", overrides=["command=train", "preset=smoke", *overrides])


def trainer(tmp_path: Path, *overrides: str) -> Trainer:
    return Trainer(config(*overrides), tmp_path)


COMPONENT_RUNS = [
    ("head=goal_polar",), ("head=none",), ("action=diffdrive_tanh",), ("action=discrete", "pretrain.actor_weight=0"),
    ("curriculum=gt_only",), ("curriculum=pred_only",), ("curriculum=constant",), ("curriculum=linear",),
    ("grad_stop=pred_episodes",), ("grad_stop=always",),
    ("encoder=nature", "obs.coarse_px=40", "obs.fine_px=40"),
    ("encoder=paper", "obs.coarse_px=40", "obs.fine_px=40", "world.num_envs=2"),
    ("encoder=keypoints", "obs.coarse_px=40", "obs.fine_px=40"),
    ("model.fusion=early",),
]


@pytest.mark.parametrize("overrides", COMPONENT_RUNS, ids=lambda o: " ".join(o))
def test_every_component_trains_a_few_hundred_steps(tmp_path, overrides):
    tr = trainer(tmp_path, "train.eval_every=0", *overrides)
    summary = tr.train()
    assert summary["env_steps"] >= 256 and (tmp_path / "metrics.csv").is_file()
    params = [p for p in tr.modules.parameters() if p.requires_grad]
    assert all(torch.isfinite(p).all() for p in params)


def test_prediction_accuracy_is_logged_split_by_whether_the_target_is_mapped(tmp_path):
    import pandas as pd

    trainer(tmp_path, "train.eval_every=0", "train.total_steps=2048").train()
    m = pd.read_csv(tmp_path / "metrics.csv")
    assert {"pred_acc", "pred_acc_seen", "pred_acc_unseen", "target_seen_frac"} <= set(m.columns)
    f = m["target_seen_frac"]
    mix = f * m["pred_acc_seen"].fillna(0) + (1 - f) * m["pred_acc_unseen"].fillna(0)
    assert np.allclose(mix, m["pred_acc"], atol=2e-4)  # the two parts make up the whole
    assert ((f > 0) == m["pred_acc_seen"].notna()).all() and (f > 0).any() and (f < 1).all()


def test_the_update_logs_its_gradient_norm_and_the_critics_explained_variance(tmp_path):
    import pandas as pd

    trainer(tmp_path, "train.eval_every=0", "train.total_steps=2048", "train.max_grad_norm=1e-6").train()
    m = pd.read_csv(tmp_path / "metrics.csv")
    assert (m["grad_norm"] > 1e-6).all()  # the norm before clipping, not after
    assert (m["explained_variance"] <= 1).all() and m["explained_variance"].notna().all()


def test_prediction_accuracy_is_logged_split_by_episode_kind_and_target_seen(tmp_path):
    import pandas as pd

    tr = trainer(tmp_path, "train.eval_every=0")
    tr.train()
    m = pd.read_csv(tmp_path / "metrics.csv")
    parts = m[["pred_acc_gt_seen", "pred_acc_gt_unseen", "pred_acc_pred_seen", "pred_acc_pred_unseen"]]
    assert len(m) >= 2 and parts.notna().any(axis=1).all()  # every sample is in one part (NaN: no samples)
    assert ((parts >= 0) & (parts <= 1) | parts.isna()).all().all()
    # the overall top-1 is a weighted mean of the four parts
    assert ((parts.min(axis=1) <= m["pred_acc"] + 1e-4) & (m["pred_acc"] <= parts.max(axis=1) + 1e-4)).all()
    # on a batch with known labels, each part is the mean over exactly its samples
    batch = tr.collect()
    shape = batch.batch_size
    assert batch["pred_correct"].shape == batch["target_seen"].shape == batch["pred_episode"].shape == shape
    g = torch.Generator().manual_seed(0)
    correct = torch.rand(shape, generator=g) < 0.4
    seen = torch.rand(shape, generator=g) < 0.5
    pred = torch.rand(shape, generator=g) < 0.5
    pred &= seen  # no prediction-episode sample without its target on the map: that part is NaN
    batch["pred_correct"], batch["target_seen"], batch["pred_episode"] = correct.float(), seen, pred
    says = torch.randint(0, 12, shape, generator=g)
    batch["prediction"] = torch.nn.functional.one_hot(says, 12).float()
    label = batch["waypoint_bin"].reshape(shape)
    row = tr._log(batch, {}, 1.0, 1.0)
    for kind, sel in (("gt", ~pred), ("pred", pred)):  # the head's and the label's rate of "straight ahead"
        assert row[f"ahead_pred_{kind}"] == pytest.approx((says[sel] == 0).float().mean().item(), abs=1e-4)
        assert row[f"ahead_label_{kind}"] == pytest.approx((label[sel] == 0).float().mean().item(), abs=1e-4)
    assert row["pred_acc_gt_seen"] == pytest.approx(correct[~pred & seen].float().mean().item(), abs=1e-4)
    assert row["pred_acc_gt_unseen"] == pytest.approx(correct[~pred & ~seen].float().mean().item(), abs=1e-4)
    assert row["pred_acc_pred_seen"] == pytest.approx(correct[pred & seen].float().mean().item(), abs=1e-4)
    assert np.isnan(row["pred_acc_pred_unseen"])
    assert row["pred_acc_gt_seen"] != row["pred_acc_pred_seen"]  # the split is by kind, not only by seen


def test_all_registered_components_are_covered():
    covered = " ".join(" ".join(o) for o in COMPONENT_RUNS)
    for kind, group in (("head", "head"), ("action", "action"), ("curriculum", "curriculum"), ("grad_stop", "grad_stop")):
        for name in registry.names(kind):
            default = {"head": "waypoint_bins", "action": "diffdrive_gaussian", "curriculum": "paper",
                       "grad_stop": "none"}[kind]
            assert name == default or f"{group}={name}" in covered, (kind, name)
    assert set(registry.names("encoder")) == {"nature_cnn", "small_cnn", "resnet18", "nature_keypoints"}


def test_spatial_softmax_keypoints_find_a_bright_spot():
    """One hot spot in a feature map: the keypoint lies on it, in [-1, 1] crop coordinates."""
    from mosab.agents.encoders import SpatialSoftmax

    kp = SpatialSoftmax(1, 1)
    with torch.no_grad():
        kp.proj.weight.fill_(50.0)
        kp.proj.bias.zero_()
    x = torch.zeros(2, 1, 9, 9)
    x[0, 0, 2, 6] = 1.0  # row 2 (y = -0.5), column 6 (x = +0.5)
    x[1, 0, 4, 4] = 1.0  # the centre: the robot
    out = kp(x)
    assert out.shape == (2, 3)
    torch.testing.assert_close(out[:, :2], torch.tensor([[0.5, -0.5], [0.0, 0.0]]), atol=1e-3, rtol=0)
    assert (out[:, 2] == 50.0).all()  # the peak logit says something is there


def test_crops_scale_straight_to_bf16_with_the_bits_of_float32_scaling():
    """Every uint8 value: scaling in bf16 gives what float32 scaling then casting gives,
    and an encoder under autocast computes the same whether its input is uint8 or prescaled."""
    from mosab.agents.encoders import nature_cnn, scale_maps

    img = torch.arange(256, dtype=torch.uint8).view(4, 1, 8, 8).expand(4, 3, 8, 8)
    ref = img.float().mul_(1.0 / 255.0).to(torch.bfloat16)
    got = scale_maps(img, torch.bfloat16)
    assert got.dtype == torch.bfloat16 and got.is_contiguous(memory_format=torch.channels_last)
    assert torch.equal(got.view(torch.int16), ref.view(torch.int16))
    torch.manual_seed(0)
    enc = nature_cnn(size_px=48, out_dim=16).eval()
    crops = torch.randint(0, 256, (3, 3, 48, 48), dtype=torch.uint8)
    with torch.no_grad(), torch.autocast("cpu", dtype=torch.bfloat16):
        assert torch.equal(enc(crops), enc(scale_maps(crops)))  # float32 in: what it got before


def test_every_ablation_composes_and_trains(tmp_path):
    from mosab.agents.checkpoint_io import write_init

    # the clones' arms start from model.init=pretrained/<file> (relative to the cwd): smoke-sized ones here
    (tmp_path / "pretrained").mkdir()
    write_init(tmp_path / "pretrained" / "bc_target_hint_moving_sym.pt", trainer(tmp_path / "init").model,
               {"made_by": "this test", "pretrain_env_steps": 192}, actor=True)
    # one evaluation block per arm, of the smoke preset's episodes
    res = run_mosab("-m", "+ablation=glob(*)", "preset=smoke", "train.total_steps=320", "train.eval_every=0",
                    "eval.splits.seen=null", f"hydra.sweep.dir={tmp_path}/sweep", cwd=tmp_path, timeout=900)
    assert res.returncode == 0, res.stderr[-3000:]
    runs = sorted((tmp_path / "sweep").glob("*/run.json"))
    arms = {json.loads(p.read_text())["arm"] for p in runs}
    expected = {p.stem for p in (Path(__file__).parents[1] / "ablations").glob("*.yaml")}
    assert arms == expected and len(expected) == 20
    for p in runs:  # learned arms train; baseline arms (agent=...) are only evaluated; all are evaluated
        learned = json.loads(p.read_text())["choices"]["agent"] is None
        assert (p.parent / "train_summary.json").is_file() == learned, p
        blocks = {b.name for b in (p.parent / "eval").iterdir()}
        assert blocks == {"unseen"} and (p.parent / "eval" / "unseen" / "episodes.csv").is_file(), p
        steps = pd.read_csv(p.parent / "eval" / "unseen" / "episodes.csv")["steps"]
        assert steps.max() <= 200, p  # every arm is judged on the same episodes


def test_paper_curriculum_schedule():
    cur = registry.get("curriculum", "paper")(seed=0)
    assert cur.probability() == pytest.approx(0.16)
    cur.update(np.zeros(40, bool), np.zeros(40, bool))  # failures: p stays
    assert cur.probability() == pytest.approx(0.16)
    cur.update(np.ones(17, bool), np.zeros(17, bool))  # window now 17/32 successes > 50%
    assert cur.probability() > 0.16
    p = cur.probability()
    cur.update(np.ones(3, bool), np.zeros(3, bool))  # fewer than 4 episodes since the last raise
    assert cur.probability() == pytest.approx(p)
    cur.update(np.ones(400, bool), np.zeros(400, bool))
    assert cur.probability() == pytest.approx(0.72)  # capped
    draws = cur.draw(10_000)
    assert abs(draws.mean() - 0.72) < 0.02
    gt_gate = registry.get("curriculum", "paper")(gate="gt", seed=0)
    gt_gate.update(np.r_[np.ones(40, bool), np.zeros(40, bool)], np.r_[np.zeros(40, bool), np.ones(40, bool)])
    assert gt_gate.probability() > 0.16  # failing prediction episodes do not hold it back
    state = cur.state_dict()
    other = registry.get("curriculum", "paper")(seed=1)
    other.load_state_dict(state)
    assert other.probability() == cur.probability() and np.array_equal(other.draw(50), cur.draw(50))


def _encoder_grad(tr: Trainer, pred_episode: torch.Tensor) -> list[torch.Tensor]:
    """Gradient of the prediction loss alone w.r.t. the encoder, per sample."""
    task = tr.task
    obs = task.observe()
    td = {k: torch.from_numpy(np.ascontiguousarray(v)) for k, v in obs.items()}
    grads = []
    for i in range(task.num_envs):
        tr.optim.zero_grad()
        mb = {k: v[i:i + 1] for k, v in td.items()}
        feat = tr.model.encoder.module(mb["coarse_map"], mb["fine_map"])
        head_feat = tr.grad_stop(feat, pred_episode[i:i + 1])
        out = tr.model.head(tr.model.head_input(head_feat, mb["state"]))
        tr.model.head.loss(out, mb).sum().backward()
        grads.append(sum(p.grad.abs().sum() for p in tr.model.encoder.parameters() if p.grad is not None))
    return grads


def test_gradient_stopping(tmp_path):
    pred = torch.tensor([True, False, True, False])
    stop = _encoder_grad(trainer(tmp_path, "grad_stop=pred_episodes", "train.bf16=false"), pred)
    assert stop[0] == 0 and stop[2] == 0 and stop[1] > 0 and stop[3] > 0
    flow = _encoder_grad(trainer(tmp_path, "grad_stop=none", "train.bf16=false"), pred)
    assert all(g > 0 for g in flow)
    probe = _encoder_grad(trainer(tmp_path, "grad_stop=always", "train.bf16=false"), pred)
    assert all(g == 0 for g in probe)


def test_a_linear_learning_rate_falls_from_train_lr_towards_zero_at_total_steps(tmp_path):
    tr = trainer(tmp_path, "model.init=null", "train.lr=0.001", "train.eval_every=0", "train.total_steps=1024")
    per_update = tr.task.num_envs * int(tr.cfg.train.rollout_steps)
    tr.train()
    lr = pd.read_csv(tmp_path / "metrics.csv")["lr"].to_numpy()
    expected = 0.001 * (1 - np.arange(len(lr)) * per_update / 1024)
    assert len(lr) == 1024 // per_update >= 2 and np.allclose(lr, expected)
    assert tr.optim.param_groups[0]["lr"] == pytest.approx(lr[-1])
    const = trainer(tmp_path / "const", "model.init=null", "train.lr_schedule=constant", "train.eval_every=0")
    const.train()
    assert "lr" not in pd.read_csv(tmp_path / "const" / "metrics.csv")  # constant runs keep their columns
    with pytest.raises(ConfigError, match="train.lr_schedule must be one of constant, linear"):
        check_types(config("train.lr_schedule=cosine"))  # the check when a job starts


def _head_reads(tr, slot: str) -> bool:
    state = torch.from_numpy(tr.task.observe()["state"])
    feat = torch.randn(state.shape[0], tr.model.encoder.module.out_dim)
    perturbed = state.clone()
    perturbed[:, tr.task.slots[slot]] += 1.0
    with torch.no_grad():
        return not torch.equal(tr.model.head(tr.model.head_input(feat, state)),
                               tr.model.head(tr.model.head_input(feat, perturbed)))


def test_head_never_sees_the_direction_input(tmp_path):
    for head in ("waypoint_bins", "goal_polar"):
        tr = trainer(tmp_path / head, f"head={head}")
        assert not _head_reads(tr, "direction") and _head_reads(tr, "goal")


def test_head_reads_the_configured_state_slots(tmp_path):
    default = trainer(tmp_path)  # not prev_action: in GT episodes it encodes the GT direction
    assert not _head_reads(default, "prev_action") and _head_reads(default, "goal")
    assert _head_reads(default, "pred_history") and _head_reads(default, "collision")
    every = trainer(tmp_path / "all", "model.head.state_slots=[prev_action,goal]")
    assert _head_reads(every, "prev_action") and not _head_reads(every, "pred_history")
    with pytest.raises(ConfigError, match="'direction' not allowed; the head may read pred_history"):
        trainer(tmp_path / "bad", "model.head.state_slots=[direction,goal]")


def test_the_cpu_preset_and_the_one_before_it():
    """preset=cpu trains the small CNN with 2 PPO epochs; preset=cpu_nature is the CPU preset
    before 2026-12-20 (NatureCNN, 4 epochs), every other key the same."""
    from omegaconf import OmegaConf

    cpu, before = config("preset=cpu"), config("preset=cpu_nature")
    assert (cpu.model.encoder.coarse.name, cpu.model.encoder.fine.name, cpu.train.epochs) == ("small_cnn", "small_cnn", 2)
    assert (before.model.encoder.coarse.name, before.model.encoder.fine.name, before.train.epochs) == \
        ("nature_cnn", "nature_cnn", 4)
    a, b = (OmegaConf.to_container(c, resolve=True) for c in (cpu, before))
    for c in (a, b):
        c["model"].pop("encoder"), c["train"].pop("epochs")
    assert a == b


def test_a_head_config_without_state_slots_reads_every_allowed_slot():
    """Checkpoints written before ``state_slots`` existed keep their head's input width."""
    from omegaconf import OmegaConf

    from mosab.agents.policy import _head_slots
    from mosab.task.state import HEAD_SLOTS

    from mosab.removed import saved_config

    head = saved_config({"model": {"head": {"name": "waypoint_bins"}}}, "old")["model"]["head"]
    assert _head_slots(OmegaConf.create(head)) == HEAD_SLOTS[:-1]  # all but the newer hint
    assert HEAD_SLOTS[-1] == "target"
    assert _head_slots(OmegaConf.create({"state_slots": ["goal", "collision"]})) == ("collision", "goal")


def test_resnet18_weights_load_from_a_local_file_and_survive_the_init(tmp_path):
    from mosab.agents.encoders import ResNet18Trunk

    torch.manual_seed(123)
    weights = {**ResNet18Trunk().state_dict(), "fc.weight": torch.zeros(1000, 512), "fc.bias": torch.zeros(1000)}
    torch.save(weights, tmp_path / "resnet18.pth")  # a torchvision resnet18 state dict has these names
    tr = trainer(tmp_path / "run", "encoder=paper", "obs.coarse_px=40", "obs.fine_px=40", "world.num_envs=2",
                 "model.init=null", f"model.encoder.coarse.weights={tmp_path / 'resnet18.pth'}")
    loaded = tr.model.encoder.module.coarse.trunk.state_dict()
    assert all(torch.equal(loaded[k], v) for k, v in weights.items() if not k.startswith("fc."))
    torch.save({"conv1.weight": torch.zeros(64, 3, 7, 7)}, tmp_path / "partial.pth")
    with pytest.raises(ConfigError, match="partial.pth.*missing"):
        trainer(tmp_path / "bad", "encoder=paper", "obs.coarse_px=40", "obs.fine_px=40", "world.num_envs=2",
                f"model.encoder.coarse.weights={tmp_path / 'partial.pth'}")


def test_each_update_logs_the_resident_memory_and_the_summary_its_peaks_at_10_and_100_percent(tmp_path):
    tr = trainer(tmp_path, "model.init=null", "train.eval_every=0", "train.total_steps=1280")  # 10 updates of 128
    summary = tr.train()
    rss = pd.read_csv(tmp_path / "metrics.csv")["rss_mb"].to_numpy()
    assert len(rss) == 10 and np.all(rss > 50)  # a process with torch loaded holds well over 50 MiB
    assert summary["peak_rss_mb_10pct"] == rss[0]  # the first update is the first 10%
    assert summary["peak_rss_mb_100pct"] == rss.max() >= summary["peak_rss_mb_10pct"]


def test_checkpoint_round_trip_and_resume(tmp_path):
    tr = trainer(tmp_path, "model.init=null", "train.eval_every=0", "train.total_steps=256", "train.checkpoint_every=1")
    tr.train()
    st = checkpoint.load(tmp_path / "checkpoints" / "latest.pt")
    assert st["counters"]["env_steps"] == 256 and "curriculum" in st and "rng" in st["env"]["world"]
    fresh = trainer(tmp_path / "other", "model.init=null", "train.eval_every=0")
    checkpoint.restore(fresh, st)
    for (k, a), b in zip(tr.modules.state_dict().items(), fresh.modules.state_dict().values()):
        assert torch.equal(a, b), k
    assert fresh.env_steps == 256 and fresh.curriculum.probability() == tr.curriculum.probability()
    # a longer run in the same folder resumes from the checkpoint instead of restarting
    more = trainer(tmp_path, "model.init=null", "train.eval_every=0", "train.total_steps=512", "train.checkpoint_every=1")
    summary = more.train()
    assert summary["env_steps"] == 512
    assert len(more.metrics.rows) == 4
    # its wall time counts the first sitting too (up to the checkpoint it resumed from)
    assert st["counters"]["wall_s"] > 0 and more.wall_s_before == st["counters"]["wall_s"]
    assert summary["wall_s"] >= round(st["counters"]["wall_s"], 1)


def test_mismatched_checkpoint_names_the_keys(tmp_path):
    tr = trainer(tmp_path, "model.init=null", "train.eval_every=0", "train.total_steps=128", "train.checkpoint_every=1")
    tr.train()
    other = trainer(tmp_path / "o", "head=none")
    with pytest.raises(Exception, match="missing in checkpoint|not in this model"):
        checkpoint.restore(other, checkpoint.load(tmp_path / "checkpoints" / "latest.pt"))


def test_train_then_evaluate_the_checkpoint(tmp_path):
    run_dir = tmp_path / "run"
    res = run_mosab("preset=smoke", f"hydra.run.dir={run_dir}", cwd=tmp_path)
    assert res.returncode == 0, res.stderr[-2000:]
    assert (run_dir / "checkpoints" / "best.pt").is_file()
    res = run_mosab("eval", f"checkpoint={run_dir}", "preset=smoke", "eval.episodes_per_scene=1",
                    f"hydra.run.dir={tmp_path}/eval", cwd=tmp_path)
    assert res.returncode == 0, res.stderr[-2000:]
    summary = json.loads(res.stdout.strip().splitlines()[-1])
    assert summary["episodes"] == 2 and summary["agent"].startswith("checkpoint:")  # smoke: eval.num_scenes=2
    res = run_mosab("eval", f"checkpoint={run_dir}", "preset=smoke", "obs.fine_px=28",
                    f"hydra.run.dir={tmp_path}/eval2", cwd=tmp_path)
    assert res.returncode == 2 and "obs.fine_px" in res.stderr  # a mismatching config is named


def test_inflate_obstacles_grows_walls_into_free_space_only():
    from mosab.agents.learned import inflate_obstacles
    from mosab.mapping.palette import Palette

    pal = Palette()
    img = np.zeros((1, 3, 9, 9), np.uint8)
    img[0, :, :, :] = np.array(pal.free, np.uint8)[:, None, None]
    img[0, :, 4, 4] = pal.wall
    img[0, :, 0, 0] = pal.unexplored
    out = inflate_obstacles(img, pal, 1.0)
    wall = (out[0].transpose(1, 2, 0) == np.array(pal.wall)).all(-1)
    assert wall[3:6, 4].all() and wall[4, 3:6].all() and not wall[0, 0] and not wall[1, 1]
    assert (inflate_obstacles(img, pal, 0.3) == img).all()


def test_mapped_weight_is_a_normalised_weighted_mean_of_the_cross_entropy():
    from mosab.agents.heads import WaypointBins

    out, label = torch.randn(6, 12), torch.tensor([1, 2, 3, 4, 5, 6])
    seen = torch.tensor([True, False, False, False, False, True])
    ce = torch.nn.functional.cross_entropy(out, label, reduction="none")
    batch = {"waypoint_bin": label, "target_seen": seen}
    assert torch.allclose(WaypointBins(10).loss(out, batch), ce)
    w = torch.where(seen, 4.0, 1.0)
    assert torch.allclose(WaypointBins(10, mapped_weight=4.0).loss(out, batch).mean(), (ce * w).sum() / w.sum())
    with pytest.raises(ConfigError, match="mapped_weight"):
        WaypointBins(10, mapped_weight=0.0)


def test_the_ground_truth_direction_diagnostic_shows_the_policy_the_label(tmp_path):
    from mosab.agents.learned import LearnedAgent

    tr = trainer(tmp_path)
    envs = np.arange(tr.task.num_envs)
    for gt in (False, True):
        LearnedAgent(tr.model, ground_truth_direction=gt).reset(tr.task, envs)
        direction = tr.task.observe()["state"][:, tr.task.slots["direction"]]
        one_hot = np.eye(tr.task.num_bins)[tr.task.labels["waypoint_bin"]]
        assert np.array_equal(direction, one_hot) == gt and (tr.task.pred_episode == (not gt)).all()


@pytest.mark.parametrize("action", ["diffdrive_gaussian", "diffdrive_tanh"])
def test_forward_only_maps_the_policy_action_onto_forward_speeds(action):
    from mosab.registry import get

    a = torch.tensor([[-1.0, 0.3], [0.0, -2.0], [1.0, 1.0], [-3.0, 0.0]])
    forward = get("action", action)(reverse=False).to_env(a)
    assert torch.equal(forward, torch.tensor([[0.0, 0.3], [0.5, -1.0], [1.0, 1.0], [0.0, 0.0]]))
    assert torch.equal(get("action", action)().to_env(a), a.clamp(-1, 1))  # the paper: reverse allowed


@pytest.mark.parametrize("linear_init, command", [(0.0, 0.5), (0.6, 0.8)])
def test_linear_init_sets_the_initial_mean_speed_and_nothing_else(tmp_path, linear_init, command):
    from tensordict import TensorDict

    tr = trainer(tmp_path, f"model.action.linear_init={linear_init}", "train.bf16=false")
    obs = tr.task.observe()
    td = TensorDict({k: torch.from_numpy(np.ascontiguousarray(obs[k])) for k in ("coarse_map", "fine_map", "state")},
                    batch_size=[tr.task.num_envs])
    with torch.no_grad():
        tr.model.encode(td)
        tr.model.actor(td)
    mean_command = tr.model.action.to_env(td["loc"])
    assert torch.allclose(mean_command[:, 0], torch.full_like(mean_command[:, 0], command), atol=0.02)
    assert mean_command[:, 1].abs().max() < 0.05  # turning still starts neutral
    with pytest.raises(ConfigError, match="model.action.linear_init must be in"):
        trainer(tmp_path / "bad", "model.action.linear_init=1.0")


def test_the_periodic_evaluation_runs_on_the_evaluations_batch_not_the_trainings(tmp_path):
    tr = trainer(tmp_path, "world.num_envs=4", "eval.num_envs=2", "train.eval_scenes=1",
                 "train.eval_episodes_per_scene=2")
    result = tr.periodic_eval()
    assert tr.task.num_envs == 4 and tr._eval_task.num_envs == 2 and result["eval_episodes"] == 2
    assert result["time_eval_s"] > 0  # metrics.csv shows what the periodic evaluation costs


def test_the_periodic_evaluations_world_holds_one_env_per_episode_and_only_their_scenes(tmp_path):
    """Its buffers fit the evaluated scenes, not the largest of the training source."""
    tr = trainer(tmp_path, "world.num_envs=4", "eval.num_envs=8", "train.eval_scenes=1",
                 "train.eval_episodes_per_scene=3")
    assert tr.periodic_eval()["eval_episodes"] == 3
    world = tr._eval_task.world
    assert world.num_envs == 3 and len(world.scenes) == 1 and len(tr.task.world.scenes) > 1
    assert world.classes.shape[1:] == world.scenes[0].shape


def test_train_task_sets_the_training_episodes_and_every_evaluation_keeps_the_protocols(tmp_path):
    from mosab.study import eval_config

    tr = trainer(tmp_path, "+train.task={k_min:2,k_max:5,max_steps:77}", "train.eval_scenes=1",
                 "train.eval_episodes_per_scene=1")
    assert (tr.task.task_cfg.k_min, tr.task.task_cfg.k_max, tr.task.task_cfg.max_steps) == (2, 5, 77)
    tr.periodic_eval()
    assert (tr._eval_task.task_cfg.k_max, tr._eval_task.task_cfg.max_steps) == (6, 200)  # the smoke preset's
    assert eval_config(tr.cfg, tmp_path, "test").task.max_steps == 200  # a study's blocks: task, not train.task
    assert trainer(tmp_path / "plain").task.task_cfg.max_steps == 200  # no train.task: the training episodes are task's
    for key in ("history", "num_categories", "k_maxx"):  # the model's shape, and a typo, are refused by name
        with pytest.raises(ConfigError, match=f"train.task cannot set {key}"):
            check_types(config(f"+train.task={{{key}:3}}"))


def test_state_inputs_reach_training_the_periodic_evaluation_and_the_checkpoints_agent(tmp_path):
    from mosab.agents.learned import load_agent

    inputs = StateInputs(target_hint=True)
    tr = trainer(tmp_path, "model.target_hint=true", "train.eval_scenes=1", "train.eval_episodes_per_scene=1")
    tr.periodic_eval()
    assert tr.task.inputs == inputs == tr._eval_task.inputs
    ev = config("checkpoint=" + str(checkpoint.save(tr, {})))
    tr._eval_task.inputs = StateInputs()
    load_agent(ev, tr._eval_task).reset(tr._eval_task, np.arange(tr._eval_task.num_envs))
    assert tr._eval_task.inputs == inputs  # the checkpoint brings its own
    assert trainer(tmp_path / "off", "+ablation=no_target_hint").task.inputs == StateInputs()  # the paper's inputs


@pytest.mark.parametrize("key, value, loads", [
    ("model.history_frame", "made", True), ("train.head_mirror", False, True), ("task.gt_kappa", None, True),
    ("model.history_frame", "heading", False), ("model.critic_privileged", True, False), ("task.gt_kappa", 3.0, False),
])
def test_a_checkpoint_holding_a_removed_switch_loads_only_at_its_old_default(tmp_path, key, value, loads):
    from omegaconf import OmegaConf

    from mosab.agents import checkpoint_io
    from mosab.agents.learned import load_agent

    tr = trainer(tmp_path)
    st = checkpoint_io.load(checkpoint.save(tr, {}))
    old = OmegaConf.create(st["config"])
    OmegaConf.update(old, key, value, force_add=True)
    path = tmp_path / "old.pt"
    torch.save({**st, "config": OmegaConf.to_yaml(old)}, path)
    ev = config(f"checkpoint={path}")
    if loads:
        agent = load_agent(ev, tr.task)  # read as if the key were not there
        assert OmegaConf.select(checkpoint_io.config(checkpoint_io.load(path)), key, default="gone") == "gone"
        assert agent.act(tr.task, tr.task.observe())[0].shape == (tr.task.num_envs, 2)
    else:
        shown = str(value).lower() if isinstance(value, bool) else value
        message = f"checkpoint '{path}' was trained with {key}={shown}, a switch removed on 2026-12-21 (see docs/"
        with pytest.raises(ConfigError, match=re.escape(message)) as err:
            load_agent(ev, tr.task)
        assert "\n" not in str(err.value)


def test_removed_keys_can_be_dropped_keeping_those_that_changed():
    from mosab import removed

    tree = {"model": {"history_frame": "heading", "hidden": 64, "head": {"encoder": "shared", "weight": 0.1}},
            "train": {"head_replay": 0}}
    assert removed.changed(tree) == {"model.history_frame": "heading"}
    assert removed.drop(tree) == {"model": {"hidden": 64, "head": {"weight": 0.1}}, "train": {}}
    assert removed.drop(tree, keep_changed=True) == {"model": {"history_frame": "heading", "hidden": 64,
                                                               "head": {"weight": 0.1}}, "train": {}}
    assert tree["model"]["head"] == {"encoder": "shared", "weight": 0.1}  # the input is left as it was


def test_bf16_auto_follows_the_hardware_and_bad_values_name_the_key(tmp_path, monkeypatch):
    from mosab import precision

    for native in (True, False):
        monkeypatch.setattr(precision, "native_bf16", lambda device="cpu", n=native: n)
        assert precision.use_bf16("auto") is native and trainer(tmp_path, "train.bf16=auto").bf16 is native
        assert precision.use_bf16(True) and not precision.use_bf16(False)  # forced either way
        # an evaluation keeps a bf16 checkpoint's setting only where bf16 is native, never a float32 one's
        assert precision.eval_bf16("auto", True) is native and not precision.eval_bf16("auto", False)
        assert precision.eval_bf16(True, False) and not precision.eval_bf16(False, True)
    with pytest.raises(ConfigError, match="train.bf16 must be auto, true or false, got 'yes'"):
        trainer(tmp_path, "train.bf16=yes")
    with pytest.raises(ConfigError, match="eval.bf16 must be auto, true or false, got 1"):
        precision.eval_bf16(1, True)


@pytest.mark.parametrize("mode, turns", [("mirror", {0}), ("rot90", {3, 6, 9}), ("mirror_rot90", None)])
def test_the_head_also_learns_from_each_minibatch_in_another_symmetry(tmp_path, mode, turns):
    from mosab.agents.mirror import mirror_label

    tr = trainer(tmp_path, f"train.head_augment={mode}", "train.eval_every=0", "train.bf16=false")
    batch = tr.collect()
    tr.advantages(batch)
    seen: list = []
    plain = tr.model.head.loss

    def spy(out, mb):
        seen.append(mb.select("coarse_map", "waypoint_bin").clone())
        return plain(out, mb)

    tr.model.head.loss = spy
    tr.update(batch)
    assert len(seen) == 2 * tr.cfg.train.epochs * (batch.numel() // tr.cfg.train.minibatch)
    for mb, other in zip(seen[0::2], seen[1::2]):
        a, b = mb["waypoint_bin"], other["waypoint_bin"]
        if mode == "mirror":
            assert torch.equal(b, mirror_label(a, 12)) and torch.equal(other["coarse_map"], mb["coarse_map"].flip(-1))
        elif mode == "rot90":
            assert set(((b - a) % 12).tolist()) <= turns
            q = ((b - a) % 12 // 3)[0].item()
            assert torch.equal(other["coarse_map"][0], torch.rot90(mb["coarse_map"][0], q, (-2, -1)))
        assert not torch.equal(other["coarse_map"], mb["coarse_map"])  # never the identity
    with pytest.raises(ConfigError, match="train.head_augment must be one of none, mirror, rot90, mirror_rot90"):
        check_types(config("train.head_augment=flip"))


def test_the_minibatch_and_its_symmetric_copy_are_encoded_in_one_pass_with_the_features_of_two(tmp_path):
    tr = trainer(tmp_path, "model.init=null", "train.eval_every=0", "train.bf16=false")  # the small CNN: no BatchNorm
    batch = tr.collect()
    tr.advantages(batch)
    mb = tr._scaled_maps(batch.exclude("next").reshape(-1).clone(False))[:64]
    other = tr.symmetric_copy(mb)
    calls = []
    hook = tr.model.encoder.module.register_forward_hook(lambda mod, args, out: calls.append(args[0].shape[0]))
    feat, other_feat = tr.encode(mb, other)
    assert calls == [128]  # one pass over both halves
    alone = [tr.encode(td, None)[0] for td in (mb, other)]
    hook.remove()
    torch.testing.assert_close(feat, alone[0], rtol=1e-5, atol=1e-5)
    torch.testing.assert_close(other_feat, alone[1], rtol=1e-5, atol=1e-5)
    assert not torch.allclose(feat, other_feat)  # the copy is another view
    none = trainer(tmp_path / "none", "model.init=null", "train.head_augment=none")
    assert none.symmetric_copy(mb) is None and none.encode(mb, None)[1] is None
