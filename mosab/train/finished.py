"""Head samples held back until their episode has ended (``train.head_labels=finished``).

Each PPO update otherwise trains the prediction head on the labels of the episodes
still running, and their next steps then use that head: the head adapts to the
apartments in flight, so training episodes see a better predictor than any
evaluation does (docs/learning.md; `mosab bench adaptation`). Releasing a sample
only once its episode is over keeps every label the head learns from out of the
episodes it then predicts in.
"""
from __future__ import annotations

import torch
from tensordict import TensorDict


class FinishedEpisodes:
    """The last ``max_rollouts`` rollouts' head samples ([N, T] each), each released
    once a ``done`` at or after it closes its episode. A sample whose episode outlasts
    the window is dropped (``dropped`` counts them): size the window to the episode limit."""

    def __init__(self, max_rollouts: int):
        if max_rollouts < 1:
            raise ValueError(f"max_rollouts must be >= 1, got {max_rollouts}")
        self.max_rollouts = max_rollouts
        self.samples: list[TensorDict] = []
        self.pending: list[torch.Tensor] = []
        self.dropped = 0

    def add(self, samples: TensorDict, done: torch.Tensor) -> TensorDict | None:
        """Adds a rollout's samples with their ``done`` flags ([N, T]); returns the
        samples whose episode has now ended, flat (None: none)."""
        if done.shape != samples.batch_size:
            raise ValueError(f"done {tuple(done.shape)} must match the samples' batch {tuple(samples.batch_size)}")
        done = done.bool()
        # what waits from earlier rollouts is an env's open episode: any done of this rollout closes it;
        # in this rollout a sample's episode has ended once a done follows it (or is its own step)
        closes = done.any(1, keepdim=True)
        self.samples.append(samples)
        self.pending.append(torch.ones_like(done))
        out = []
        for i, pending in enumerate(self.pending):
            ended = done.flip(1).cummax(1).values.flip(1) if i == len(self.pending) - 1 else closes
            release = pending & ended
            if release.any():
                out.append(self.samples[i][release])
                pending &= ~release
        while self.samples and (not self.pending[0].any() or len(self.samples) > self.max_rollouts):
            self.dropped += int(self.pending[0].sum())
            del self.samples[0], self.pending[0]
        return torch.cat(out) if out else None

    def __len__(self) -> int:
        """Samples still waiting for their episode to end."""
        return int(sum(int(p.sum()) for p in self.pending))
