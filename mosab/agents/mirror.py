"""Left-right mirror of observations and labels: an augmentation the sight label allows.

Mirroring the world about the robot's heading axis mirrors everything the
prediction head sees.  A crop is a true top view, heading up, with pixel
centres symmetric about the robot (:mod:`mosab.mapping.crops`), so its mirror is
an exact flip of the columns, the overlay's mark k landing where mark -k is
drawn.  Bin k lies k * 360/B degrees counter-clockwise from ahead, so a mirrored
bin is -k mod B; the angular action changes sign; the goal, collisions and pose
variances are unchanged.  The sight label is equivariant (it rotates and mirrors
with the scene; the grid walk's label is not), so (mirrored observation,
mirrored label) is a valid new training sample.
"""
from __future__ import annotations

import torch

from mosab.task.state import slots, state_dim


def mirror_bins(num_bins: int) -> torch.Tensor:
    """Index permutation p with mirrored[..., k] = x[..., p[k]]: bin k <-> bin -k mod B."""
    return (-torch.arange(num_bins)) % num_bins


def mirror_maps(maps: torch.Tensor) -> torch.Tensor:
    """Crops [..., C, S, S] flipped left-right."""
    return maps.flip(-1)


def mirror_state(state: torch.Tensor, num_bins: int, history: int, num_categories: int) -> torch.Tensor:
    """The state vector [N, D] of the mirrored world (:mod:`mosab.task.state`)."""
    sl = slots(num_bins, history, num_categories)
    base = state_dim(num_bins, history, num_categories)
    perm = mirror_bins(num_bins).to(state.device)
    out = state.clone()
    out[:, sl["direction"]] = state[:, sl["direction"]][:, perm]
    # the state ends in 0-2 per-bin hint slots (frontier, target): each mirrors as the direction does
    hints = state[:, base:].reshape(len(state), -1, num_bins)
    out[:, base:] = hints[..., perm].reshape(len(state), -1)
    hist = state[:, sl["pred_history"]].reshape(len(state), history, num_bins)
    out[:, sl["pred_history"]] = hist[..., perm].reshape(len(state), history * num_bins)
    out[:, sl["prev_action"]] = mirror_command(state[:, sl["prev_action"]])
    return out


def mirror_command(command: torch.Tensor) -> torch.Tensor:
    """A (linear, angular) command [..., 2] in the mirrored world: the turn changes sign."""
    return torch.cat([command[..., :1], -command[..., 1:]], -1)


def mirror_label(bins: torch.Tensor, num_bins: int) -> torch.Tensor:
    return (-bins) % num_bins


# What a prediction head's loss reads of a sample: its observations and labels.
HEAD_KEYS = ("coarse_map", "fine_map", "state", "waypoint_bin", "goal_angle", "goal_dist", "pred_episode",
             "target_seen")


def head_sample(batch):
    """The head's observations and labels of ``batch`` (those it has), sharing storage."""
    return batch.select(*[k for k in HEAD_KEYS if k in batch.keys()])


def mirror_batch(batch, num_bins: int, history: int, num_categories: int):
    """A TensorDict of observations and labels, mirrored (a new TensorDict)."""
    out = head_sample(batch).clone(False)
    out["coarse_map"] = mirror_maps(batch["coarse_map"])
    out["fine_map"] = mirror_maps(batch["fine_map"])
    out["state"] = mirror_state(batch["state"], num_bins, history, num_categories)
    if "waypoint_bin" in batch.keys():
        out["waypoint_bin"] = mirror_label(batch["waypoint_bin"], num_bins)
    if "goal_angle" in batch.keys():
        out["goal_angle"] = -batch["goal_angle"]
    return out
