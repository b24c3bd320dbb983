"""``mosab bench predictor``: how well can the direction label be predicted, and by what?

An instrument for the prediction head, judged on fixed data rather than on each
policy's own rollouts (whose states differ from run to run):

1. log datasets from rollouts of a named behaviour (``bench.predictor.behaviour``:
   sgolam, oracle or random, with ``action_noise``; or ``checkpoint``, the learned
   agent given by ``checkpoint=``) on the train and on the test apartments: both
   crops, the state, the label, whether the target is on the map, the episode kind;
   with ``relabel=<run>`` the training data also holds that learned agent's own states,
   the behaviour's commands as their labels (DAgger, Ross et al., 2011: a clone learns
   what the behaviour would do where the clone itself drives, e.g. at walls);
2. train and score on the unseen (test) apartments:

   - **A** the configured encoder + head from scratch, supervised;
   - **B** a checkpoint's encoder, frozen, with a new head (with ``checkpoint=``);
   - **C** a checkpoint's head as it is (with ``checkpoint=``);
   - **D** baselines: the most frequent training bin, the bearing of the closest
     target when it is on the map (else the most frequent bin), and the bin of
     the target slot's nearest path (``model.target_hint``, read off the crop;
     else the most frequent bin);
   - **A_mapped_only** A trained and scored on the samples with the target on
     the map only: whether the network can read the label where it is in view;
   - **A_scratch_symmetric** (with ``augment``) A's distributions averaged over
     the symmetries it trained on (test-time augmentation); likewise
     **C_checkpoint_head_symmetric** for a head PPO trained with ``train.head_augment``;
   - **P_clone_head** (with ``model.init=<file>`` or ``pretrain``, a clone the cache
     holds) the pre-trained head of :mod:`mosab.pretrain.stage` as it is, and its
     actor's commands (P_clone_actor) where it has one.

Each reports top-1 and within-one-bin, overall and split by whether the target
is on the map.  B >> C: the head is starved; A >> B: the encoder is starved;
A ~ D: the network cannot represent the label (A_mapped_only near D's bearing
says it can, and that the mixed data teaches it something else).  The bench
writes no clone: ``mosab pretrain`` makes them.
"""
from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
import torch
from omegaconf import open_dict

from mosab.errors import ConfigError
# the teacher's data and the supervised training are pre-training's (Dataset: the bench's datasets)
from mosab.pretrain.data import Dataset, Net, batches, clone_mask, collect, crop_slot, for_model, train_supervised

BUDGETS = {  # env steps per env (train, test), sample stride, epochs
    "tiny": (48, 24, 2, 1),
    "default": (9000, 1500, 2, 8),
    "large": (27000, 1500, 2, 8),  # 3x the training data; the test data is default's, so the two compare
}


@dataclass(frozen=True)
class Settings:
    """``bench.predictor``, checked, with its budget spelt out."""
    behaviour: str
    budget: str
    train_steps: int
    test_steps: int
    stride: int
    epochs: int
    relabel: str | None
    relabel_steps: int  # 0 without relabel
    augment: str
    actor_weight: float
    actor_min_linear: float
    seed: int
    clone: str | None  # model.init's file (variant P)


def settings(cfg) -> Settings:
    """``bench.predictor`` with its budget spelt out (its values are checked when the job starts: mosab/guard.py)."""
    p = cfg.bench.predictor
    train_steps, test_steps, stride, epochs = BUDGETS[str(p.budget)]
    relabel_steps = 0 if p.relabel is None else int(p.relabel_steps) if p.relabel_steps is not None else train_steps
    return Settings(str(p.behaviour), str(p.budget), train_steps, test_steps, stride,
                    int(p.epochs) if p.epochs is not None else epochs, None if p.relabel is None else str(p.relabel),
                    relabel_steps, str(p.augment), float(p.actor_weight), float(p.actor_min_linear), int(cfg.seed),
                    _clone(cfg))


def _clone(cfg) -> str | None:
    """The file of ``model.init``: itself, or with ``pretrain`` the clone the cache holds for this config."""
    from mosab.pretrain import stage as pretrain

    if cfg.model.init is None:
        return None
    if str(cfg.model.init) != pretrain.PRETRAIN:
        return str(cfg.model.init)
    path = pretrain.find(cfg)
    if path is None:
        raise ConfigError(f"model.init=pretrain: pretrain.cache={cfg.pretrain.cache} holds no clone of this config; "
                          f"make it with `mosab pretrain` and the same overrides (the bench writes none)")
    return path


def run(cfg) -> dict:
    """The benchmark: JSON-ready figures (see the module doc)."""
    from mosab.precision import use_bf16
    from mosab.runinfo import set_threads

    s = settings(cfg)
    set_threads(int(cfg.train.threads))
    bf16 = use_bf16(cfg.train.bf16)
    torch.manual_seed(s.seed)
    t0 = time.perf_counter()
    parts, test = datasets(cfg, s)
    out = describe(cfg, s, parts, test)
    out["collect_s"] = round(time.perf_counter() - t0, 1)
    train, test = laid_out(cfg, parts, test, cfg.model)
    variants = baselines(cfg, train, test)
    t1 = time.perf_counter()
    out.update(scratch(cfg, s, train, test, variants, bf16))
    out["train_a_s"] = round(time.perf_counter() - t1, 1)
    out.update(mapped_only(cfg, s, train, test, bf16))
    if cfg.checkpoint is not None:
        out.update(checkpoint_variants(cfg, s, parts, test, variants, bf16))
    if s.clone is not None:
        out.update(clone_variant(cfg, s.clone, train, test, variants, bf16))
    num_bins = int(cfg.world.geodesic.num_bins)
    for name, pred in variants.items():
        for k, v in scores(pred, test, num_bins).items():
            out[f"{name}_{k}"] = v
    best = "A_scratch"
    out.update(top1_unseen_apartments=out[f"{best}_top1"], top1_target_mapped=out[f"{best}_top1_target_mapped"],
               top1_target_unmapped=out[f"{best}_top1_target_unmapped"],
               within1_target_mapped=out[f"{best}_within1_target_mapped"], wall_s=round(time.perf_counter() - t0, 1))
    return out


def datasets(cfg, s: Settings) -> tuple[list[Dataset], Dataset]:
    """The training data (the behaviour's, and with relabel the checkpoint's states: DAgger's
    aggregate) and the test data, each as the behaviour's rollouts lay the states out."""
    p = cfg.bench.predictor

    def on(split: str, steps: int, stride: int, seed: int, driver: str | None = None) -> Dataset:
        ev = cfg.copy()
        with open_dict(ev):
            ev.scenes.split = split
            if split == "train" and p.train_scenes is not None:
                ev.scenes.num_scenes = int(p.train_scenes)
        return collect(ev, steps, stride, seed, s.behaviour, float(p.action_noise), p.cache, driver)

    parts = [on("train", s.train_steps, s.stride, s.seed)]
    test = on("test", s.test_steps, s.stride + 1, s.seed + 1)  # odd stride: other phases of the episodes
    if s.relabel is not None:
        parts.append(on("train", s.relabel_steps, s.stride, s.seed + 2, driver=s.relabel))
    return parts, test


def describe(cfg, s: Settings, parts: list[Dataset], test: Dataset) -> dict:
    """The JSON's account of the settings and the data."""
    seen = np.concatenate([d.seen for d in parts])
    p, n = cfg.bench.predictor, int(cfg.world.num_envs)
    return {"what": "predictor", "behaviour": s.behaviour, "budget": s.budget, "label": str(cfg.world.geodesic.label),
            "train_samples": len(seen), "test_samples": len(test),
            "train_target_mapped_frac": round(float(seen.mean()), 4),
            "test_target_mapped_frac": round(float(test.seen.mean()), 4),
            "train_env_steps": (s.train_steps + s.relabel_steps) * n, "epochs": s.epochs, "relabel": s.relabel,
            "relabel_env_steps": s.relabel_steps * n, "augment": s.augment, "actor_weight": s.actor_weight,
            "actor_min_linear": s.actor_min_linear,
            "train_scenes": int(p.train_scenes if p.train_scenes is not None else cfg.scenes.num_scenes),
            "torch_threads": int(cfg.train.threads)}  # "threads" (bench.threads) are the rollouts' numba threads


def laid_out(cfg, parts: list[Dataset], test: Dataset, model_cfg) -> tuple[Dataset, Dataset]:
    """The training data (its parts joined) and the test data, their states as ``model_cfg`` reads them."""
    parts = [for_model(d, cfg, model_cfg) for d in parts]
    return (parts[0] if len(parts) == 1 else parts[0] + parts[1]), for_model(test, cfg, model_cfg)


def baselines(cfg, train: Dataset, test: Dataset) -> dict:
    """D: the most frequent training bin, the mapped target's bearing, the target slot's best bin."""
    from mosab.mapping.frontier import target_path_closeness

    majority = int(np.bincount(train.label, minlength=int(cfg.world.geodesic.num_bins)).argmax())
    target = crop_slot(test, cfg, target_path_closeness)  # the way along free space to a mapped target
    return {"D_majority": np.full(len(test), majority),
            "D_mapped_bearing": np.where(test.seen, test.goal_bin, majority),
            "D_target_path": np.where(target.any(1), target.argmax(1), majority)}


def _dims(cfg) -> tuple[int, int, int]:
    return int(cfg.world.geodesic.num_bins), int(cfg.task.history), int(cfg.task.num_categories)


def _model(model_cfg, data: Dataset, dims: tuple[int, int, int]):
    """A new model of ``model_cfg``'s ``model`` for ``data``'s crops (the bench scores a head)."""
    from mosab.pretrain.data import new_model

    model = new_model(model_cfg, data, *dims)
    if model.head is None:
        raise ConfigError("bench predictor needs a prediction head (head=waypoint_bins), got head=none")
    return model


def _net(model, bf16: bool) -> Net:
    return Net(model, bf16).to(memory_format=torch.channels_last)


def scratch(cfg, s: Settings, train: Dataset, test: Dataset, variants: dict, bf16: bool) -> dict:
    """A: the configured encoder + head (and with actor_weight the actor) trained from scratch."""
    out, dims = {}, _dims(cfg)
    model = _model(cfg, train, dims)
    net = _net(model, bf16)
    if s.actor_weight > 0:
        from mosab.agents.policy import FusionBody

        model.action.from_env(torch.zeros(1, 2))  # a clear error for an action that cannot be cloned
        constant = torch.from_numpy(np.flatnonzero(train.state.std(0) < 1e-6))  # e.g. SGoLAM's empty predictions
        next(m for m in model.actor.modules() if isinstance(m, FusionBody)).silence_state(constant)
        out["A_actor_silenced_inputs"] = len(constant)
    cloned = clone_mask(train, s.actor_min_linear)
    if s.actor_weight > 0:
        out["A_actor_samples_frac"] = round(float(cloned.mean()), 4)
    train_supervised(net, train, s.epochs, float(cfg.bench.predictor.lr), s.seed, augment=s.augment, dims=dims,
                     actor_weight=s.actor_weight, cloned=cloned)
    if s.actor_weight > 0:
        out.update(action_scores(_predict_actions(net, test), test, "A_actor"))
    variants["A_scratch"] = _predict(net, test)
    if s.augment != "none":
        variants["A_scratch_symmetric"] = _predict_symmetric(net, test, s.augment, dims)
    out["A_train_top1"] = scores(_predict(net, train), train, dims[0])["top1"]
    return out


def mapped_only(cfg, s: Settings, train: Dataset, test: Dataset, bf16: bool) -> dict:
    """A_mapped_only, the capacity check: can it read the label where the target is in view?"""
    if not (train.seen.any() and test.seen.any()):
        return {}
    dims = _dims(cfg)
    mapped_train, mapped_test = train.subset(train.seen), test.subset(test.seen)
    torch.manual_seed(s.seed)
    net = _net(_model(cfg, train, dims), bf16)
    train_supervised(net, mapped_train, s.epochs, float(cfg.bench.predictor.lr), s.seed, augment=s.augment, dims=dims)
    return {f"A_mapped_only_{k}": v for k, v in scores(_predict(net, mapped_test), mapped_test, dims[0]).items()
            if k.endswith("_target_mapped")}


def checkpoint_variants(cfg, s: Settings, parts: list[Dataset], test: Dataset, variants: dict, bf16: bool) -> dict:
    """C: a checkpoint's head as it is (and its actor's commands); B: its encoder frozen, a new head."""
    from mosab.agents import checkpoint_io

    path = checkpoint_io.of(cfg)
    st = checkpoint_io.load(path)
    ck_cfg = checkpoint_io.config(st, f"checkpoint {str(path)!r}")
    train, test = laid_out(cfg, parts, test, ck_cfg.model)
    out, dims = {}, _dims(cfg)
    ck = _model(ck_cfg, train, dims)
    ck.modules().load_state_dict(st["model"])
    ck_net = _net(ck, bf16)
    variants["C_checkpoint_head"] = _predict(ck_net, test)
    ck_augment = str(ck_cfg.train.head_augment)  # what its head trained on in PPO
    if ck_augment != "none":
        variants["C_checkpoint_head_symmetric"] = _predict_symmetric(ck_net, test, ck_augment, dims)
    if ck_net.actor is not None and ck.action.dim == 2:  # how close it drives to the behaviour
        out.update(action_scores(_predict_actions(ck_net, test), test, "C_checkpoint_actor"))
    fresh = _model(ck_cfg, train, dims).head  # B: a new head of the same shape trained on its frozen features
    ck_net.head = fresh
    for q in ck_net.encoder.parameters():
        q.requires_grad_(False)
    train_supervised(ck_net, train, s.epochs, float(cfg.bench.predictor.lr), s.seed, params=fresh.parameters(),
                     augment=s.augment, dims=dims)
    variants["B_frozen_encoder"] = _predict(ck_net, test)
    out["checkpoint"] = str(cfg.checkpoint)
    return out


def clone_variant(cfg, path: str, train: Dataset, test: Dataset, variants: dict, bf16: bool) -> dict:
    """P: a clone (:mod:`mosab.pretrain.stage`), its head as it is and its actor's commands where it has one."""
    from mosab.agents.checkpoint_io import load, load_init

    model = _model(cfg, train, _dims(cfg))
    load_init(model, path)
    net = _net(model, bf16)
    variants["P_clone_head"] = _predict(net, test)
    out = {"clone": path}
    if "actor" in load(path):
        out.update(action_scores(_predict_actions(net, test), test, "P_clone_actor"))
    return out


def scores(pred: np.ndarray, data: Dataset, num_bins: int) -> dict:
    """top-1 and within-one-bin, overall and split by target on the map."""
    off = np.abs(((pred - data.label) + num_bins // 2) % num_bins - num_bins // 2)
    out = {}
    for name, mask in (("", np.ones(len(data), bool)), ("_target_mapped", data.seen),
                       ("_target_unmapped", ~data.seen)):
        out[f"top1{name}"] = round(float((off[mask] == 0).mean()), 4) if mask.any() else float("nan")
        out[f"within1{name}"] = round(float((off[mask] <= 1).mean()), 4) if mask.any() else float("nan")
    return out


def _predict(net, data: Dataset) -> np.ndarray:
    net.eval()
    out = []
    with torch.no_grad(), net.autocast():
        for b in batches(data, np.arange(len(data)), 512, net.bf16):
            out.append(net(b["coarse_map"], b["fine_map"], b["state"]).argmax(-1))
    return torch.cat(out).numpy()


def _predict_symmetric(net, data: Dataset, augment: str, dims: tuple[int, int, int]) -> np.ndarray:
    """The arg-max of the head's distributions averaged over the symmetries ``augment`` trained
    on (test-time augmentation), each turned back into the sample's own bins."""
    from mosab.agents import mirror as mir

    nb = dims[0]
    bins = torch.arange(nb)
    net.eval()
    out = []
    with torch.no_grad(), net.autocast():
        for b in batches(data, np.arange(len(data)), 512, net.bf16):
            n, total = len(b), 0.0
            for f, q in mir.group(augment):
                flip, quarters = torch.full((n,), f), torch.full((n,), q)
                c, fi, st, _, _ = mir.transform(b["coarse_map"], b["fine_map"], b["state"], b["waypoint_bin"],
                                                b["action"], dims, flip, quarters)
                where = mir.rotate_label(mir.mirror_label(bins, nb) if f else bins, nb, q)  # bin k in the view
                total = total + net(c, fi, st).float().softmax(-1)[:, where]
            out.append(total.argmax(-1))
    return torch.cat(out).numpy()


def _predict_actions(net, data: Dataset) -> np.ndarray:
    """float32 [M, 2]: the env command of the actor's mean action on each sample."""
    net.eval()
    out = []
    with torch.no_grad():
        for b in batches(data, np.arange(len(data)), 512, net.bf16):
            with net.autocast():
                feat = net.features(b["coarse_map"], b["fine_map"])
            out.append(net.action.to_env(net.action_mean(feat, b["state"])))
    return torch.cat(out).numpy()


def action_scores(pred: np.ndarray, data: Dataset, prefix: str) -> dict:
    """How close an actor's commands come to the behaviour's: mean squared error per
    component, that of the behaviour's mean command (the baseline), and how often the
    turn goes the same way where the behaviour turns (|w| > 0.2)."""
    turning = np.abs(data.action[:, 1]) > 0.2
    return {f"{prefix}_mse": round(float(((pred - data.action) ** 2).mean()), 4),
            f"{prefix}_mse_mean_command": round(float(((data.action.mean(0) - data.action) ** 2).mean()), 4),
            f"{prefix}_turn_agree": round(float((np.sign(pred[turning, 1]) == np.sign(data.action[turning, 1])).mean()),
                                          4) if turning.any() else float("nan")}
