"""Gradient stopping, registered as ``grad_stop``: which samples' prediction loss
reaches the shared map encoder.  Each maps (map features, prediction-episode
mask) to the features the head reads."""
from __future__ import annotations

import torch

from mosab.registry import register


@register("grad_stop", "none")
def flow_everywhere(feat: torch.Tensor, pred_episode: torch.Tensor) -> torch.Tensor:
    """The paper: prediction gradients flow into the encoder from every episode."""
    return feat


@register("grad_stop", "pred_episodes")
def stop_in_prediction_episodes(feat: torch.Tensor, pred_episode: torch.Tensor) -> torch.Tensor:
    """no_grad_flow: for prediction-episode samples the loss does not reach the encoder."""
    mask = pred_episode.reshape(-1, 1).to(feat.dtype)
    return mask * feat.detach() + (1 - mask) * feat


@register("grad_stop", "always")
def stop_always(feat: torch.Tensor, pred_episode: torch.Tensor) -> torch.Tensor:
    """The head is a pure probe: its loss never reaches the encoder."""
    return feat.detach()
