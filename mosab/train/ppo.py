"""``mosab train``: PPO on torchrl with a shared map encoder and a prediction head.

One readable loop (after CleanRL's ppo_continuous_action and torchrl's PPO
recipe): collect ``rollout_steps`` from the batched env with the current policy,
estimate advantages with GAE from the values stored during the rollout, then
``epochs`` passes of minibatch updates of L_ppo + lambda * L_pred, the encoder
run once per minibatch (ClipPPOLoss is given only the heads): :meth:`Trainer.iterate`.
``train.total_steps`` is the whole budget: PPO runs on what the pre-training of
``model.init`` (:mod:`mosab.pretrain.stage`) leaves of it.
"""
from __future__ import annotations

import contextlib
import math
import signal
import threading
import time
from pathlib import Path

import numpy as np
import torch
from tensordict import TensorDict
from torchrl.envs.utils import ExplorationType, set_exploration_type
from torchrl.objectives import ClipPPOLoss
from torchrl.objectives.value.functional import vec_generalized_advantage_estimate

from mosab import io, runinfo
from mosab.agents.actions import LOG_PROB, POLICY_ACTION
from mosab.agents.encoders import scale_maps
from mosab.agents.mirror import other_symmetries, transform_batch
from mosab.agents.policy import SearchModel, build_model
from mosab.errors import ConfigError, Stopped, TrainingDiverged
from mosab.precision import use_bf16
from mosab.progress import Progress
from mosab.registry import get
from mosab.task.config import training_task
from mosab.task.core import StateInputs, build_task
from mosab.task.torchrl_env import MultiObjectSearchEnv
from mosab.pretrain import stage as pretrain
from mosab.train import checkpoint
from mosab.train.logger import CsvLog

LOSS_KEYS = ("loss_objective", "loss_critic", "loss_entropy")


def run(cfg, run_dir: Path):
    return Trainer(cfg, Path(run_dir)).train()


class Trainer:
    def __init__(self, cfg, run_dir: Path):
        self.cfg, self.run_dir, t = cfg, run_dir, cfg.train
        runinfo.set_threads(int(t.threads))
        self.device = torch.device(cfg.device)
        self.bf16 = use_bf16(t.bf16, self.device)  # train.bf16=auto: only where the hardware computes it
        self.curriculum = get("curriculum", cfg.curriculum.name)(
            seed=int(cfg.seed), **{k: v for k, v in cfg.curriculum.items() if k != "name"})
        self.grad_stop = get("grad_stop", cfg.grad_stop.name)
        self.task = build_task(training_task(cfg))  # periodic evaluations keep cfg.task
        self.task.episode_mode = self.curriculum.draw
        self.task.inputs = StateInputs.of(cfg.model)
        self.env = MultiObjectSearchEnv(self.task, device=self.device)  # outputs land on the model's device
        tc = self.task.task_cfg
        self.model: SearchModel = build_model(cfg, self.task.observe(), self.task.num_bins, tc.history,
                                              tc.num_categories)
        # model.init: a supervised start (mosab/pretrain/stage.py; a resumed run's checkpoint overwrites it); its
        # env steps count toward train.total_steps
        self.pretrain = pretrain.initialise(self.model, cfg)
        self.pretrain_env_steps = self.pretrain["pretrain_env_steps"]
        self.modules = self.model.modules().to(self.device)
        if bool(t.channels_last):
            self.model.encoder.to(memory_format=torch.channels_last)
        self.loss = ClipPPOLoss(self.model.actor, self.model.critic, clip_epsilon=float(t.clip),
                                entropy_coeff=float(t.entropy), critic_coeff=float(t.value_coef),
                                loss_critic_type="l2", normalize_advantage=True)
        self.loss.set_keys(action=POLICY_ACTION, sample_log_prob=LOG_PROB)
        params = list({id(p): p for p in self.modules.parameters()}.values())
        fused = bool(t.fused_adam) and all(p.is_floating_point() for p in params)
        self.optim = torch.optim.Adam(params, lr=float(t.lr), eps=float(t.adam_eps), fused=fused)
        self.lr_schedule = str(t.lr_schedule)  # values are checked when the job starts (mosab/guard.py)
        self.head_weight = float(cfg.model.head.weight) if self.model.head is not None else 0.0
        self.head_augment = str(t.head_augment) if self.model.head is not None else "none"
        self.actor_warmup_updates = int(t.actor_warmup_updates)
        self.env_steps, self.updates = 0, 0
        self.best_score = -math.inf
        # training wall time: earlier sittings (a resumed run's checkpoint) plus this one's
        self.wall_s_before, self._sitting_start = 0.0, time.perf_counter()
        self.metrics = CsvLog(run_dir / "metrics.csv")
        self.episodes = CsvLog(run_dir / "episodes.csv")
        self._td = None
        self.timers = {"forward": 0.0, "env": 0.0}  # seconds in the rollout, summed (benchmarks)

    # -- acting -----------------------------------------------------------------
    def _autocast(self):
        return torch.autocast(self.device.type, dtype=torch.bfloat16, enabled=self.bf16)

    def act(self, td: TensorDict, temperature: float = 1.0) -> TensorDict:
        """Encoder, actor, critic and head on ``td`` (no grad); writes the env
        ``action`` and the ``prediction`` passed back to the env."""
        m = self.model
        with self._autocast():
            m.encode(td)
        m.actor(td)
        m.critic(td)
        if m.head is not None:
            out = m.head(m.head_input(td["map_feat"], td["state"]))
            td["prediction"] = m.head.distribution(out.float(), temperature)
            td["pred_correct"] = m.head.accuracy(out.float(), td)
        td["action"] = m.action.to_env(td[POLICY_ACTION])
        return td

    def collect(self) -> TensorDict:
        steps = []
        td = self._td if self._td is not None else self.env.reset()
        with torch.no_grad(), set_exploration_type(ExplorationType.RANDOM):
            for _ in range(int(self.cfg.train.rollout_steps)):
                t0 = time.perf_counter()
                self.act(td)
                t1 = time.perf_counter()
                td, td_next = self.env.step_and_maybe_reset(td)
                self.timers["forward"] += t1 - t0
                self.timers["env"] += time.perf_counter() - t1
                steps.append(td.exclude("map_feat", "actor_hidden", "loc", "scale", "logits"))
                td = td_next
        self._td = td
        return torch.stack(steps, dim=1)  # [N, T]

    # -- learning -----------------------------------------------------------------
    def advantages(self, batch: TensorDict) -> None:
        """GAE from the values stored in the rollout; the critic runs only on the
        last next-observation and on truncated steps (bootstrap)."""
        t = self.cfg.train
        value = batch["state_value"]
        next_value = torch.cat([value[:, 1:], torch.zeros_like(value[:, :1])], 1)
        needs = batch["next", "truncated"].squeeze(-1).clone()
        needs[:, -1] = True
        if needs.any():
            nxt = batch["next"][needs].clone()
            with torch.no_grad(), self._autocast():
                self.model.encoder(nxt)
            nxt["map_feat"] = nxt["map_feat"].float()
            with torch.no_grad():
                self.model.critic(nxt)
            next_value[needs] = nxt["state_value"]
        reward = batch["next", "reward"] * float(t.reward_scale)
        adv, target = vec_generalized_advantage_estimate(
            float(t.gamma), float(t.gae_lambda), value, next_value, reward,
            done=batch["next", "done"], terminated=batch["next", "terminated"], time_dim=-2)
        batch["advantage"], batch["value_target"] = adv, target

    def learning_rate(self) -> float:
        """``train.lr`` under ``train.lr_schedule``: constant, or linear from it towards 0 at the
        end of the budget (CleanRL's annealing; a resumed run with a larger total follows the new
        total from where it stands)."""
        lr = float(self.cfg.train.lr)
        if self.lr_schedule == "linear":
            lr *= max(0.0, 1.0 - self.env_steps / self.ppo_budget())
        return lr

    def update(self, batch: TensorDict) -> dict:
        """PPO's update, as CleanRL's loop: ``epochs`` passes over the batch in random minibatches,
        each through the encoder once, ClipPPOLoss on the actor and critic plus ``head_weight`` times
        :meth:`head_loss`, one clipped Adam step; returns the stats averaged over the minibatches."""
        t, m = self.cfg.train, self.model
        lr = self.learning_rate()
        for group in self.optim.param_groups:
            group["lr"] = lr
        flat = self._scaled_maps(batch.exclude("next").reshape(-1).clone(False))
        warmup = self.updates < self.actor_warmup_updates  # the critic catches up; PPO leaves the actor alone
        sums: dict[str, float] = {}
        count = 0
        for _ in range(int(t.epochs)):
            for idx in torch.randperm(flat.numel()).split(int(t.minibatch)):
                if len(idx) < 2:  # BatchNorm needs two samples; one leftover sample is skipped
                    continue
                mb = flat[idx]  # indexing copies already (a TensorDict clone would copy the crops again)
                other = self.symmetric_copy(mb)
                feat, other_feat = self.encode(mb, other)
                mb["map_feat"] = feat.detach() if warmup else feat
                lv = self.loss(mb)
                loss = lv["loss_critic"] if warmup else sum(lv[k] for k in LOSS_KEYS)
                step = {}
                if m.head is not None:
                    step["loss_pred"] = self.head_loss(mb, feat, other, other_feat)
                    loss = loss + self.head_weight * step["loss_pred"]
                if not torch.isfinite(loss):
                    raise FloatingPointError(f"non-finite loss at update {self.updates}")
                self.optim.zero_grad(set_to_none=True)
                loss.backward()
                # the norm before clipping: above train.max_grad_norm every step is scaled down
                step["grad_norm"] = torch.nn.utils.clip_grad_norm_(self.modules.parameters(), float(t.max_grad_norm))
                self.optim.step()
                step.update((k, lv[k]) for k in (*LOSS_KEYS, "entropy", "clip_fraction") if k in lv.keys())
                for k, v in step.items():
                    sums[k] = sums.get(k, 0.0) + float(v.detach())
                count += 1
        out = {k: v / max(count, 1) for k, v in sums.items()}
        if self.lr_schedule != "constant":  # a constant run's metrics keep their columns
            out["lr"] = lr
        return out

    def symmetric_copy(self, mb: TensorDict) -> TensorDict | None:
        """With ``train.head_augment``, the minibatch's head samples each in another of the view's
        symmetries (mirrored and / or turned, the labels moving with them); else None."""
        if self.head_augment == "none":
            return None
        tc = self.task.task_cfg
        flip, quarters = other_symmetries(self.head_augment, mb.batch_size[0])  # torch's RNG: checkpointed
        return transform_batch(mb, (self.model.num_bins, tc.history, tc.num_categories), flip, quarters)

    def encode(self, mb: TensorDict, other: TensorDict | None) -> tuple[torch.Tensor, torch.Tensor | None]:
        """The map features (float32) of the minibatch and of its symmetric copy, in one encoder
        pass over both: the same features as two passes where the encoder has no BatchNorm (with
        it, as in ResNet-18, the batch statistics are those of both halves)."""
        maps = ("coarse_map", "fine_map")
        both = mb.select(*maps) if other is None else torch.cat([mb.select(*maps), other.select(*maps)])
        if other is not None and bool(self.cfg.train.channels_last):  # a quarter turn leaves channels_last
            for key in maps:
                both[key] = both[key].contiguous(memory_format=torch.channels_last)
        with self._autocast():
            self.model.encoder(both)
        feat = both["map_feat"].float()
        n = mb.batch_size[0]
        return (feat, None) if other is None else (feat[:n], feat[n:])

    def head_loss(self, mb: TensorDict, feat: torch.Tensor, other: TensorDict | None = None,
                  other_feat: torch.Tensor | None = None) -> torch.Tensor:
        """The head's mean loss on a minibatch whose map features are ``feat`` (their gradient
        reaches the encoder under the gradient-stopping rule); with a symmetric copy (``other``,
        :meth:`symmetric_copy`) the mean with that on the copy."""
        m = self.model

        def on(sample: TensorDict, shared: torch.Tensor) -> torch.Tensor:
            feat = self.grad_stop(shared, sample["pred_episode"])
            return m.head.loss(m.head(m.head_input(feat, sample["state"])).float(), sample).mean()

        loss = on(mb, feat)
        if other is not None:
            loss = 0.5 * (loss + on(other, other_feat))
        return loss

    def _scaled_maps(self, td: TensorDict) -> TensorDict:
        """The batch's map crops as the encoders compute on them (bf16 when autocast
        is on), converted once for all epochs."""
        t = self.cfg.train
        dtype = torch.bfloat16 if self.bf16 else torch.float32
        fmt = torch.channels_last if bool(t.channels_last) else torch.contiguous_format
        for key in ("coarse_map", "fine_map"):
            td[key] = scale_maps(td[key], dtype, fmt)
        return td

    # -- the loop ---------------------------------------------------------------------
    def rollout(self) -> TensorDict:
        """A rollout of the current policy, in eval mode (BatchNorm on its running statistics)."""
        self.modules.eval()
        return self.collect()

    def learn(self, batch: TensorDict, keep_rng: bool = False) -> dict:
        """The advantages of a rollout (still in eval mode), then the update in train mode, stopped
        at the first non-finite loss or parameter; ``keep_rng``: the update draws from a fork of
        torch's RNG, so the next rollout draws as without it."""
        self.advantages(batch)
        self.modules.train()
        try:
            with torch.random.fork_rng() if keep_rng else contextlib.nullcontext():
                stats = self.update(batch)
        except FloatingPointError:
            raise self._diverged("the loss is not finite") from None
        self._check_finite()  # before anything is saved: latest.pt keeps the last good weights
        return stats

    def iterate(self) -> tuple[TensorDict, dict, float, float]:
        """One training iteration: :meth:`rollout`, then :meth:`learn` on it; returns the batch,
        the update's stats and the seconds of each part."""
        t0 = time.perf_counter()
        batch = self.rollout()
        t1 = time.perf_counter()
        stats = self.learn(batch)
        return batch, stats, t1 - t0, time.perf_counter() - t1

    def ppo_budget(self) -> int:
        """PPO's env steps: ``train.total_steps`` less those of the pre-training (model.init)."""
        return int(self.cfg.train.total_steps) - self.pretrain_env_steps

    def train(self) -> dict:
        t = self.cfg.train
        per_update = self.task.num_envs * int(t.rollout_steps)
        budget = self.ppo_budget()
        if budget < per_update:
            raise ConfigError(f"train.total_steps={int(t.total_steps)} leaves {budget} env steps for PPO after the "
                              f"pre-training's {self.pretrain_env_steps}, below one rollout ({per_update}); "
                              f"set train.total_steps >= {self.pretrain_env_steps + per_update}")
        checkpoint.maybe_resume(self)
        progress = Progress(budget, str(t.progress), start=self.env_steps, label=str(self.cfg.arm))
        self._sitting_start = time.perf_counter()
        with _SignalFlag(signal.SIGTERM, signal.SIGUSR2) as stop:  # SLURM preemption; submitit's time-limit warning
            while self.env_steps + per_update <= budget:
                batch, stats, t_collect, t_update = self.iterate()
                self.env_steps += per_update
                self.updates += 1
                self.curriculum.env_steps = self.env_steps
                row = self._log(batch, stats, t_collect, t_update)
                if int(t.eval_every) and self.updates % int(t.eval_every) == 0:
                    row.update(self.periodic_eval())
                self.metrics.write(row)
                saved = self.updates % int(t.checkpoint_every) == 0 or self.env_steps + per_update > budget
                if saved or stop.received:
                    checkpoint.save(self, row)
                progress.update(self.env_steps, row)
                if stop.received and self.env_steps + per_update <= budget:
                    progress.close()
                    stop.forward()  # e.g. submitit's SIGUSR2 handler requeues the job, which resumes from latest.pt
                    raise Stopped(f"{stop.name}: stopped after update {self.updates} ({self.env_steps} env steps) "
                                  f"with a checkpoint; continue with `mosab resume {self.run_dir}`")
        progress.close()
        summary = {"env_steps": self.env_steps, **self.pretrain,
                   "updates": self.updates, "wall_s": round(self.wall_s(), 1),
                   "best_eval_success": None if self.best_score == -math.inf else self.best_score,
                   **self._peak_memory(budget)}
        io.write_json(self.run_dir / "train_summary.json", summary)
        return summary

    def _peak_memory(self, budget: int) -> dict:
        """The largest resident memory (metrics.csv's ``rss_mb``) over the first 10% of PPO's budget
        and over all of it: equal figures say the run does not grow (a leak would show at 100%)."""
        rows = [(int(r["env_steps"]), float(r["rss_mb"])) for r in self.metrics.rows if r.get("rss_mb") not in (None, "")]
        if not rows:
            return {}
        early = [mb for steps, mb in rows if steps <= 0.1 * budget] or [rows[0][1]]
        return {"peak_rss_mb_10pct": max(early), "peak_rss_mb_100pct": max(mb for _, mb in rows)}

    def wall_s(self) -> float:
        """Seconds of training so far, over every sitting of the run (each up to its last checkpoint)."""
        return self.wall_s_before + time.perf_counter() - self._sitting_start

    def _check_finite(self) -> None:
        """Stop at the first non-finite parameter or BatchNorm statistic, naming it."""
        tensors = [*self.modules.named_parameters(), *self.modules.named_buffers()]
        tensors = [(n, v) for n, v in tensors if v.is_floating_point()]
        if not bool(torch.stack([v.isfinite().all() for _, v in tensors]).all()):
            name = next(n for n, v in tensors if not bool(v.isfinite().all()))
            raise self._diverged(f"parameter {name} is not finite (nan/inf)")

    def _diverged(self, what: str) -> TrainingDiverged:
        latest = self.run_dir / checkpoint.CKPT_DIR / "latest.pt"
        kept = f"the last good checkpoint {latest} is kept" if latest.is_file() else "no checkpoint was written yet"
        return TrainingDiverged(f"training diverged in update {self.updates + 1}: {what}; {kept}; "
                                f"lower train.lr (now {float(self.cfg.train.lr):g}) or check the rewards")

    def _log(self, batch: TensorDict, stats: dict, t_collect: float, t_update: float) -> dict:
        nxt = batch["next"]
        done = nxt["done"].squeeze(-1)
        row = {"update": self.updates, "env_steps": self.env_steps,
               "sps": round(batch.numel() / (t_collect + t_update), 1),
               "time_collect_s": round(t_collect, 3), "time_update_s": round(t_update, 3),
               "rss_mb": round(runinfo.rss_mb(), 1), "curriculum_p": round(self.curriculum.probability(), 4),
               **{k: round(v, 6) for k, v in stats.items()}}
        if self.model.head is not None:  # top-1 overall, and split by whether the target is on the map yet
            correct, seen = batch["pred_correct"].float(), batch["target_seen"]
            row["pred_acc"] = round(float(correct.mean()), 4)
            row["pred_acc_seen"] = round(float(correct[seen].mean()), 4) if seen.any() else float("nan")
            row["pred_acc_unseen"] = round(float(correct[~seen].mean()), 4) if (~seen).any() else float("nan")
            row["target_seen_frac"] = round(float(seen.float().mean()), 4)
            # the same per episode kind (ground-truth direction input or the policy's own prediction)
            pred_ep = batch["pred_episode"]
            if pred_ep.shape != seen.shape or correct.shape != seen.shape:
                raise ValueError(f"pred_episode {tuple(pred_ep.shape)}, pred_correct {tuple(correct.shape)} and "
                                 f"target_seen {tuple(seen.shape)} must all be [N, T]")
            ahead_pred = batch["prediction"].argmax(-1) == 0
            ahead_label = batch["waypoint_bin"].reshape(seen.shape) == 0
            for kind, in_kind in (("gt", ~pred_ep), ("pred", pred_ep)):
                for part, on_map in (("seen", seen), ("unseen", ~seen)):
                    sel = in_kind & on_map
                    row[f"pred_acc_{kind}_{part}"] = round(float(correct[sel].mean()), 4) if sel.any() else float("nan")
                # how often the head says "straight ahead" (bin 0), against how often the label is: ground-truth
                # episodes make it the label's usual answer, a bias that costs the prediction episodes
                for name, ahead in (("pred", ahead_pred), ("label", ahead_label)):
                    row[f"ahead_{name}_{kind}"] = round(float(ahead[in_kind].float().mean()), 4) \
                        if in_kind.any() else float("nan")
        if "value_target" in batch.keys():  # after the advantages: CleanRL's explained variance (1: a perfect critic)
            target, value = batch["value_target"].flatten(), batch["state_value"].flatten()
            var = float(target.var())
            row["explained_variance"] = round(1.0 - float((target - value).var()) / var, 4) if var > 0 else float("nan")
        log_std = [p for n, p in self.model.actor.named_parameters() if n.endswith("log_std")]
        if log_std:
            row["action_std"] = round(float(log_std[0].detach().exp().mean()), 4)
        ended = nxt[done]
        success = ended["success"].cpu().numpy()
        pred = ended["pred_episode"].cpu().numpy()
        self.curriculum.update(success, pred)
        row["episodes"] = int(len(success))
        row["success"] = float(success.mean()) if len(success) else float("nan")
        row["success_gt"] = float(success[~pred].mean()) if (~pred).any() else float("nan")
        row["success_pred"] = float(success[pred].mean()) if pred.any() else float("nan")
        row["return_mean"] = float(batch["next", "reward"].sum() / max(self.task.num_envs, 1))
        for i in range(len(success)):
            self.episodes.write({"env_steps": self.env_steps, "k": int(ended["k"][i]),
                                 "num_found": int(ended["num_found"][i]), "success": bool(success[i]),
                                 "pred_episode": bool(pred[i]), "steps": int(ended["steps"][i]),
                                 "path_length": round(float(ended["path_length"][i]), 3),
                                 "collisions": int(ended["collisions"][i]),
                                 "ref_optimal": round(float(ended["ref_optimal"][i]), 3)})
        return row

    def periodic_eval(self) -> dict:
        """Prediction-only, deterministic evaluation on a fixed small episode set; the
        best checkpoint is chosen by its success."""
        from mosab.train.periodic import evaluate_training_policy

        result = evaluate_training_policy(self)
        if result["eval_success"] > self.best_score:
            self.best_score = result["eval_success"]
            checkpoint.save(self, result, best=True)
        return result


class _SignalFlag:
    """Records a signal instead of dying mid-update, so the training loop can save
    a checkpoint at its next safe point (SLURM sends SIGTERM before killing;
    submitit sends SIGUSR2 before the time limit)."""

    def __init__(self, *signums: int):
        self.signums, self.received, self._old = signums, None, {}

    @property
    def name(self) -> str:
        return signal.Signals(self.received).name if self.received else ""

    def __enter__(self) -> "_SignalFlag":
        if threading.current_thread() is threading.main_thread():  # handlers live in the main thread only
            self._old = {s: signal.signal(s, self._handle) for s in self.signums}
        return self

    def _handle(self, signum, frame) -> None:
        self.received = signum

    def forward(self) -> None:
        """Hand the received signal to the handler that was there before (a callable one)."""
        old = self._old.get(self.received)
        if callable(old):
            old(self.received, None)

    def __exit__(self, *exc) -> None:
        for s, old in self._old.items():
            signal.signal(s, signal.SIG_DFL if old is None else old)
