"""The learned agent's network: a shared map encoder, a prediction head, and a
late-fused actor and critic.

Late fusion (the default, ``model.fusion=late``): the state vector (with the
direction input) has its own MLP, and the map features enter through a narrow
LayerNorm'd projection (384 -> 32) before the last hidden layer.  A measured
hint (shared/docs/prototype-notes.md) is that concatenating a 12-value direction
with hundreds of raw CNN features in the first layer (``fusion=early``, the
paper's SB3 MLP) stalls PPO for millions of steps.
"""
from __future__ import annotations

from dataclasses import dataclass

import torch
from tensordict.nn import TensorDictModule
from torch import nn
from torchrl.modules import ValueOperator

from mosab.errors import ConfigError
from mosab.registry import get
from mosab.task.core import StateInputs
from mosab.task.state import HEAD_SLOTS, state_dim_of


class FusionBody(nn.Module):
    """[map features, state] -> hidden (64, tanh)."""

    def __init__(self, map_dim: int, state_dim: int, direction: slice | None, hidden: int = 64,
                 fusion: str = "late", map_proj: int = 32):
        super().__init__()
        self.direction = direction  # zeroed when the policy must not see a direction input
        self.fusion, self.state_dim = fusion, state_dim
        if fusion == "late":
            self.map_branch = nn.Sequential(nn.Linear(map_dim, map_proj), nn.LayerNorm(map_proj), nn.Tanh())
            self.state_branch = nn.Sequential(nn.Linear(state_dim, hidden), nn.Tanh(), nn.Linear(hidden, hidden),
                                              nn.Tanh())
            self.out = nn.Sequential(nn.Linear(hidden + map_proj, hidden), nn.Tanh())
        else:  # early (mosab/guard.py checks the choice)
            self.out = nn.Sequential(nn.Linear(map_dim + state_dim, hidden), nn.Tanh(), nn.Linear(hidden, hidden),
                                     nn.Tanh())

    @torch.no_grad()
    def silence_state(self, columns: torch.Tensor) -> None:
        """Zero the first layer's weights on these state columns: inputs a behaviour clone's data
        held constant (SGoLAM makes no predictions) then do not move the clone when PPO fills
        them; their weights still get gradients, so PPO can learn to read them."""
        if self.fusion == "late":
            self.state_branch[0].weight[:, columns] = 0.0
        else:
            self.out[0].weight[:, self.out[0].in_features - self.state_dim + columns] = 0.0

    def forward(self, map_feat: torch.Tensor, state: torch.Tensor) -> torch.Tensor:
        if self.direction is not None:
            state = state.clone()
            state[:, self.direction] = 0.0
        if self.fusion == "late":
            return self.out(torch.cat([self.state_branch(state), self.map_branch(map_feat)], -1))
        return self.out(torch.cat([map_feat, state], -1))


@dataclass
class SearchModel:
    """The torchrl modules of one model (they share the encoder's parameters)."""

    encoder: TensorDictModule  # coarse_map, fine_map -> map_feat
    actor: nn.Module  # ProbabilisticActor: map_feat, state -> policy_action (+ log-prob)
    critic: ValueOperator  # map_feat, state -> state_value
    head: nn.Module | None  # prediction head (None: map-only)
    action: object  # the action parametrisation (to_env)
    head_index: torch.Tensor  # state columns the head may read
    num_bins: int

    def modules(self) -> nn.ModuleDict:
        mods = {"encoder": self.encoder, "actor": self.actor, "critic": self.critic}
        if self.head is not None:
            mods["head"] = self.head
        return nn.ModuleDict(mods)

    def encode(self, td) -> None:
        """Write ``map_feat`` into ``td``, computed in the caller's autocast, stored as float32."""
        self.encoder(td)
        td["map_feat"] = td["map_feat"].float()

    def head_input(self, map_feat: torch.Tensor, state: torch.Tensor) -> torch.Tensor:
        return torch.cat([map_feat, state[:, self.head_index]], -1)


def build_model(cfg, obs: dict, num_bins: int, history: int, num_categories: int) -> SearchModel:
    """The model named by ``cfg.model`` for observations shaped like ``obs``."""
    from mosab.agents.encoders import MapEncoder

    m = cfg.model
    enc_cfg = m.encoder
    coarse = _encoder(enc_cfg.coarse, obs["coarse_map"].shape[-1], 256)
    fine = _encoder(enc_cfg.fine, obs["fine_map"].shape[-1], 128)
    map_encoder = MapEncoder(coarse, fine)
    sl = StateInputs.of(m).slots(num_bins, history, num_categories)
    state_dim = state_dim_of(sl)
    head_cls = get("head", m.head.name)
    head_index = torch.tensor([i for k in _head_slots(m.head) for i in range(sl[k].start, sl[k].stop)],
                              dtype=torch.long)
    head = head_cls(in_dim=map_encoder.out_dim + len(head_index), num_bins=num_bins,
                    **{k: v for k, v in m.head.items() if k not in ("name", "weight", "temperature", "state_slots")})
    direction = sl["direction"] if head is None else None
    body = lambda: FusionBody(map_encoder.out_dim, state_dim, direction, m.hidden, m.fusion, m.map_proj)
    action = get("action", m.action.name)(**{k: v for k, v in m.action.items() if k != "name"})
    actor = action.actor(TensorDictModule(body(), ["map_feat", "state"], ["actor_hidden"]), m.hidden)
    critic = ValueOperator(_Critic(body(), m.hidden), in_keys=["map_feat", "state"])
    _init(actor, critic)
    action.init_actor(actor)
    encoder = TensorDictModule(map_encoder, ["coarse_map", "fine_map"], ["map_feat"])
    return SearchModel(encoder, actor, critic, head, action, head_index, num_bins)


def _head_slots(head_cfg) -> tuple[str, ...]:
    """The state slots the head reads, in state order."""
    names = tuple(head_cfg.state_slots)
    bad = [n for n in names if n not in HEAD_SLOTS]
    if bad:
        raise ConfigError(f"model.head.state_slots: {', '.join(map(repr, bad))} not allowed; the head may read "
                          f"{', '.join(HEAD_SLOTS)} (never the direction input)")
    return tuple(n for n in HEAD_SLOTS if n in names)  # state order, whatever the config's


class _Critic(nn.Module):
    """The value head: the fusion body, then one linear unit."""

    def __init__(self, body: FusionBody, hidden: int):
        super().__init__()
        self.body, self.value = body, nn.Linear(hidden, 1)

    def forward(self, map_feat, state):
        return self.value(self.body(map_feat, state))


def _encoder(cfg, size_px: int, out_dim: int) -> nn.Module | None:
    if cfg is None or cfg.name in (None, "none"):
        return None
    kwargs = {k: v for k, v in cfg.items() if k != "name"}
    return get("encoder", cfg.name)(size_px=size_px, out_dim=out_dim, **kwargs)


def _init(actor: nn.Module, critic: nn.Module) -> None:
    """Orthogonal init of the MLPs (gain sqrt 2; the action layer 0.01, the value 1)
    as in SB3/CleanRL.  Encoders keep their own init, so loaded weights survive."""
    for module, last_gain in ((actor, 0.01), (critic, 1.0)):
        linears = [m for m in module.modules() if isinstance(m, nn.Linear)]
        for lin in linears:
            nn.init.orthogonal_(lin.weight, 2 ** 0.5)
            nn.init.zeros_(lin.bias)
        nn.init.orthogonal_(linears[-1].weight, last_gain)
