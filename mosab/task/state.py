"""The robot-state vector of the paper's architecture figure, slot by slot.

| slot | dim | content |
|---|---|---|
| ``direction`` | B | the direction input: the ground-truth waypoint bin (one-hot) in ground-truth episodes, the previous step's predicted distribution in prediction episodes; uniform 1/B at reset |
| ``pred_history`` | H*B | the H predicted distributions before the current one, oldest first (zeros at reset); predictions in every kind of episode, never the ground truth; each in the heading it was made at |
| ``pose_var`` | 2 | variance (ddof 0, m²) of x and of y over the last H poses |
| ``pred_circvar`` | 1 | circular variance 1 - \\|mean(exp(i θ))\\| in [0, 1] of the last H predicted directions, θ = centre angle (rad) of each prediction's arg-max bin (0 before any prediction) |
| ``collision`` | 1 | collision flag of the last step |
| ``collision_recent`` | 1 | fraction of the last H steps with a collision |
| ``prev_action`` | 2 | the action just executed, clipped to [-1, 1] |
| ``goal`` | C | still-wanted target categories (1 = still to find) |
| ``target`` | B or 0 | with `model.target_hint`: per direction bin, how close a still-wanted target on the map comes along the coarse crop's free space (:func:`mosab.mapping.frontier.target_path_closeness`); absent otherwise |

Everything but ``direction`` is computed from predictions, poses, collisions,
actions and the goal, never from the ground truth, so the prediction head may
consume :data:`HEAD_SLOTS` without seeing the label.  By default
(``model.head.state_slots`` in conf/head/) it does not read ``prev_action``: in
ground-truth episodes the action is the policy's answer to the ground-truth
direction, so a head reading it can decode the label from the behaviour, a
shortcut that fails in prediction episodes (see the README).
"""
from __future__ import annotations

import numpy as np


def slots(num_bins: int = 12, history: int = 16, num_categories: int = 6, target: bool = False) -> dict[str, slice]:
    """Name -> slice of each slot in the state vector (``target``: with the per-bin target slot,
    last, so that every other slot keeps its place)."""
    dims = [("direction", num_bins), ("pred_history", history * num_bins), ("pose_var", 2), ("pred_circvar", 1),
            ("collision", 1), ("collision_recent", 1), ("prev_action", 2), ("goal", num_categories)]
    dims += [("target", num_bins)] if target else []
    out, at = {}, 0
    for name, dim in dims:
        out[name] = slice(at, at + dim)
        at += dim
    return out


def state_dim(num_bins: int = 12, history: int = 16, num_categories: int = 6, target: bool = False) -> int:
    return state_dim_of(slots(num_bins, history, num_categories, target))


def state_dim_of(layout: dict[str, slice]) -> int:
    """The length of a state vector with the slots ``layout``."""
    return max(s.stop for s in layout.values())


#: Slots the prediction head may see (everything but the direction input; ``target`` only
#: where the state has it, with `model.target_hint`).
HEAD_SLOTS = ("pred_history", "pose_var", "pred_circvar", "collision", "collision_recent", "prev_action", "goal",
              "target")


class StateHistory:
    """Ring buffers of the last H predictions, poses and collisions for N envs."""

    def __init__(self, num_envs: int, num_bins: int, history: int):
        self.num_bins, self.history = num_bins, history
        self.preds = np.zeros((num_envs, history, num_bins), np.float32)
        self.n_preds = np.zeros(num_envs, np.int64)
        self.poses = np.zeros((num_envs, history, 2), np.float64)
        self.n_poses = np.zeros(num_envs, np.int64)
        self.collisions = np.zeros((num_envs, history), np.float32)
        self.last_pred = np.full((num_envs, num_bins), 1.0 / num_bins, np.float32)

    #: the ring buffers, all of the history's state
    FIELDS = ("preds", "n_preds", "poses", "n_poses", "collisions", "last_pred")

    def state_dict(self) -> dict:
        return {k: getattr(self, k).copy() for k in self.FIELDS}

    def load_state_dict(self, st: dict) -> None:
        for k in self.FIELDS:
            if np.shape(st[k]) != getattr(self, k).shape:
                raise ValueError(f"state history {k}: shape {np.shape(st[k])}, expected {getattr(self, k).shape}")
            setattr(self, k, np.array(st[k], getattr(self, k).dtype))

    def reset(self, env_ids: np.ndarray, xy: np.ndarray) -> None:
        self.preds[env_ids] = 0.0
        self.n_preds[env_ids] = 0
        self.poses[env_ids] = xy[:, None, :]
        self.n_poses[env_ids] = 1
        self.collisions[env_ids] = 0.0
        self.last_pred[env_ids] = 1.0 / self.num_bins

    def push(self, prediction: np.ndarray | None, xy: np.ndarray, collided: np.ndarray) -> None:
        """After a step: the prediction that chose it (None: keep uniform), the new
        positions and the collision flags.  Oldest entries drop out first."""
        if prediction is not None:
            self.preds = np.roll(self.preds, -1, axis=1)
            # the previous "current" prediction enters the history (not the reset's uniform)
            self.preds[:, -1] = np.where(self.n_preds[:, None] > 0, self.last_pred, 0.0)
            self.last_pred = np.asarray(prediction, np.float32).reshape(self.last_pred.shape)
            self.n_preds += 1
        self.poses = np.roll(self.poses, -1, axis=1)
        self.poses[:, -1] = xy
        self.n_poses = np.minimum(self.n_poses + 1, self.history)
        self.collisions = np.roll(self.collisions, -1, axis=1)
        self.collisions[:, -1] = collided

    def pose_var(self) -> np.ndarray:
        """[N, 2] variance of x and y over the recorded poses (at most H)."""
        h = self.history
        valid = np.arange(h)[None, :] >= (h - self.n_poses)[:, None]
        w = valid / valid.sum(1, keepdims=True)
        mean = (self.poses * w[..., None]).sum(1)
        return ((self.poses - mean[:, None]) ** 2 * w[..., None]).sum(1)

    def pred_circvar(self) -> np.ndarray:
        """[N] circular variance of the arg-max directions of the recorded predictions,
        each in the frame it was made in."""
        h, b = self.history, self.num_bins
        # the current prediction plus the history: the last H distributions made
        seq = np.concatenate([self.preds[:, 1:], self.last_pred[:, None]], axis=1)
        n = np.minimum(self.n_preds, h)
        valid = np.arange(h)[None, :] >= (h - n)[:, None]
        theta = np.argmax(seq, axis=-1) * (2 * np.pi / b)
        c = (np.cos(theta) * valid).sum(1)
        s = (np.sin(theta) * valid).sum(1)
        r = np.hypot(c, s) / np.maximum(n, 1)
        return np.where(n > 0, 1.0 - r, 0.0)
