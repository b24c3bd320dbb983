"""Prediction heads, registered as ``head``.

A head reads the shared map features, the robot state without the direction
input (:data:`mosab.task.state.HEAD_SLOTS`) and the goal vector; it never sees
the ground-truth direction.  It produces the distribution over direction bins
that the env draws as the overlay and feeds back in prediction episodes.
"""
from __future__ import annotations

import math

import torch
import torch.nn.functional as F
from torch import nn

from mosab.errors import ConfigError
from mosab.registry import register


def _mlp(sizes: list[int]) -> nn.Sequential:
    layers: list[nn.Module] = []
    for a, b in zip(sizes[:-1], sizes[1:]):
        layers += [nn.Linear(a, b), nn.Tanh()]
    return nn.Sequential(*layers[:-1])  # no activation on the output: free logits


class _Head(nn.Module):
    def __init__(self, in_dim: int, out_dim: int, hidden: list[int], num_bins: int):
        super().__init__()
        self.norm = nn.LayerNorm(in_dim)  # map features and state live on different scales
        self.net = _mlp([in_dim, *hidden, out_dim])
        self.num_bins = num_bins

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.net(self.norm(x))


@register("head", "waypoint_bins")
class WaypointBins(_Head):
    """12-bin softmax over the direction to the next waypoint (cross-entropy)."""

    def __init__(self, in_dim: int, num_bins: int = 12, hidden=(256, 128), mapped_weight: float = 1.0, **_):
        super().__init__(in_dim, num_bins, list(hidden), num_bins)
        if mapped_weight <= 0:
            raise ConfigError(f"model.head.mapped_weight must be > 0, got {mapped_weight}")
        self.mapped_weight = float(mapped_weight)

    def loss(self, out: torch.Tensor, batch) -> torch.Tensor:
        """Per-sample cross-entropy; with ``mapped_weight`` != 1, samples whose target
        is on the map weigh that much more, normalised so the mean is the weighted mean."""
        ce = F.cross_entropy(out, batch["waypoint_bin"].long().reshape(-1), reduction="none")
        if self.mapped_weight == 1.0:
            return ce
        seen = batch["target_seen"].reshape(-1)
        w = torch.where(seen, self.mapped_weight, 1.0).to(ce.dtype)
        return ce * w / w.mean()

    def distribution(self, out: torch.Tensor, temperature: float = 1.0) -> torch.Tensor:
        return torch.softmax(out / temperature, -1)

    def accuracy(self, out: torch.Tensor, batch) -> torch.Tensor:
        return (out.argmax(-1) == batch["waypoint_bin"].long()).float()


@register("head", "goal_polar")
class GoalPolar(_Head):
    """The goal-prediction baseline: closest target's angle as (cos, sin), 1 - cos
    loss, and its distance, L1 on log distance."""

    def __init__(self, in_dim: int, num_bins: int = 12, hidden=(256, 128), kappa: float = 4.0, **_):
        super().__init__(in_dim, 3, list(hidden), num_bins)
        self.kappa = kappa  # concentration of the bin distribution made from the angle
        centres = torch.arange(num_bins) * (2 * math.pi / num_bins)
        self.register_buffer("centres", centres, persistent=False)

    def angle(self, out: torch.Tensor) -> torch.Tensor:
        return torch.atan2(out[:, 1], out[:, 0])

    def loss(self, out: torch.Tensor, batch) -> torch.Tensor:
        ang = 1.0 - torch.cos(self.angle(out) - batch["goal_angle"])
        dist = (out[:, 2] - torch.log1p(batch["goal_dist"])).abs()
        return ang + dist

    def distribution(self, out: torch.Tensor, temperature: float = 1.0) -> torch.Tensor:
        """A von Mises-shaped distribution over the bins around the predicted angle."""
        logits = self.kappa * torch.cos(self.centres[None] - self.angle(out)[:, None])
        return torch.softmax(logits / temperature, -1)

    def accuracy(self, out: torch.Tensor, batch) -> torch.Tensor:
        err = torch.remainder(self.angle(out) - batch["goal_angle"] + math.pi, 2 * math.pi) - math.pi
        return (err.abs() < math.pi / self.num_bins).float()  # within half a bin


@register("head", "none")
def no_head(in_dim: int, **_) -> None:
    """The map-only baseline: no head and no direction input for the policy."""
    return None
