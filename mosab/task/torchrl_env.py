"""The task as a batched torchrl environment (``batch_size=[N]``).

Inputs per step: ``action`` [N, 2] in [-1, 1] and, optionally, ``prediction``
[N, B] (the agent's predicted waypoint distribution for the observation it
acted on: drawn in the next crops, kept in the state history, fed back as the
direction input in prediction episodes).  ``prediction`` is a state entry: it
is carried from step to step when the agent does not write it.

Outputs: ``coarse_map``/``fine_map`` uint8 [N, 3, S, S], ``state`` float32,
``goal``, the labels
(``waypoint_bin``, ``waypoint_angle``, ``goal_angle``, ``goal_dist``,
``goal_bin``, ``target_seen``) and per-episode statistics
(``num_found``, ``k``, ``success``, ``path_length``, ``ref_optimal``,
``ref_greedy``, ...).  Partial resets follow
torchrl's ``_reset`` mask; ``terminated`` (all found, or too many collisions) and
``truncated`` (step limit) are declared separately.
"""
from __future__ import annotations

import numpy as np
import torch
from tensordict import TensorDict, TensorDictBase
from torchrl.data import Bounded, Categorical, Composite, Unbounded
from torchrl.envs import EnvBase

from mosab.task.core import SearchTask

_INT_STATS = ("num_found", "k", "steps", "collisions")
_FLOAT_STATS = ("path_length", "ref_optimal", "ref_greedy")
_BOOL_STATS = ("success", "pred_episode")


class MultiObjectSearchEnv(EnvBase):
    """N multi-object search episodes as one torchrl env."""

    batch_locked = True

    def __init__(self, task: SearchTask, device: str | torch.device = "cpu"):
        super().__init__(device=device, batch_size=torch.Size([task.num_envs]))
        self.task = task
        n, b = task.num_envs, task.num_bins
        obs = task.observe()
        img = lambda a: Bounded(0, 255, shape=a.shape, dtype=torch.uint8, device=device)
        flt = lambda shape: Unbounded(shape=shape, dtype=torch.float32, device=device)
        spec = {"coarse_map": img(obs["coarse_map"]), "fine_map": img(obs["fine_map"]),
                "state": flt(obs["state"].shape),
                "goal": Bounded(0.0, 1.0, shape=obs["goal"].shape, dtype=torch.float32, device=device),
                "waypoint_bin": Categorical(b, shape=(n,), dtype=torch.int64, device=device),
                "goal_bin": Categorical(b, shape=(n,), dtype=torch.int64, device=device),
                "waypoint_angle": flt((n,)), "goal_angle": flt((n,)), "goal_dist": flt((n,))}
        spec.update({k: Unbounded(shape=(n,), dtype=torch.int64, device=device) for k in _INT_STATS})
        spec.update({k: flt((n,)) for k in _FLOAT_STATS})
        spec.update({k: Categorical(2, shape=(n,), dtype=torch.bool, device=device)
                     for k in (*_BOOL_STATS, "target_seen")})
        self.observation_spec = Composite(spec, shape=(n,))
        self.state_spec = Composite(prediction=Bounded(0.0, 1.0, shape=(n, b), dtype=torch.float32, device=device),
                                    shape=(n,))
        self.action_spec = Bounded(-1.0, 1.0, shape=(n, 2), dtype=torch.float32, device=device)
        self.reward_spec = Unbounded(shape=(n, 1), dtype=torch.float32, device=device)
        flag = lambda: Categorical(2, shape=(n, 1), dtype=torch.bool, device=device)
        self.done_spec = Composite(done=flag(), terminated=flag(), truncated=flag(), shape=(n,))

    def _observation(self) -> dict[str, torch.Tensor]:
        out = {k: torch.from_numpy(np.ascontiguousarray(v)) for k, v in self.task.observe().items()}
        info = self.task.info()
        out.update({k: torch.from_numpy(info[k].astype(np.int64)) for k in _INT_STATS})
        out.update({k: torch.from_numpy(info[k].astype(np.float32)) for k in _FLOAT_STATS})
        out.update({k: torch.from_numpy(info[k].astype(bool)) for k in _BOOL_STATS})
        out["prediction"] = torch.from_numpy(self.task.history.last_pred.copy())
        return out

    def _reset(self, tensordict: TensorDictBase | None = None, **kwargs) -> TensorDictBase:
        n = self.task.num_envs
        if tensordict is not None and "_reset" in tensordict.keys():
            ids = np.flatnonzero(tensordict.get("_reset").reshape(n).cpu().numpy())
        else:
            ids = np.arange(n)
        self.task.reset(ids)
        return self.current()

    def current(self) -> TensorDictBase:
        """The observation of the task's current state, as a reset returns it, without
        stepping or resetting (a trainer resuming from a checkpoint continues from it)."""
        false = torch.zeros((self.task.num_envs, 1), dtype=torch.bool)
        return TensorDict({**self._observation(), "done": false, "terminated": false.clone(),
                           "truncated": false.clone()}, batch_size=self.batch_size, device=self.device)

    def _step(self, tensordict: TensorDictBase) -> TensorDictBase:
        action = tensordict.get("action").detach().cpu().numpy()
        pred = tensordict.get("prediction", None)
        pred = None if pred is None else pred.detach().cpu().float().numpy()
        reward, terminated, truncated, _ = self.task.step(action, pred)
        term = torch.from_numpy(terminated).reshape(-1, 1)
        trunc = torch.from_numpy(truncated).reshape(-1, 1)
        return TensorDict({**self._observation(), "reward": torch.from_numpy(reward).reshape(-1, 1),
                           "done": term | trunc, "terminated": term, "truncated": trunc},
                          batch_size=self.batch_size, device=self.device)

    def _set_seed(self, seed: int | None) -> None:
        self.task.seed(seed)
