"""Action parametrisations, registered as ``action``.

Each maps the actor's last hidden layer to a distribution over the *policy
action* (what PPO's log-probabilities refer to) and converts a policy action to
the env's differential-drive command in [-1, 1]^2.
"""
from __future__ import annotations

import torch
from tensordict.nn import TensorDictModule
from torch import nn
from torchrl.modules import IndependentNormal, OneHotCategorical, ProbabilisticActor, TanhNormal

from mosab.errors import ConfigError
from mosab.registry import register

#: The sampled policy action (what log-probabilities refer to) and its log-probability;
#: ``to_env`` turns it into the env's ``action``.
POLICY_ACTION = "policy_action"
LOG_PROB = "policy_action_log_prob"


class _ScaleParam(nn.Module):
    """loc from a linear layer, a state-independent learned log-std."""

    def __init__(self, hidden: int, dim: int, log_std_init: float):
        super().__init__()
        self.loc = nn.Linear(hidden, dim)
        self.log_std = nn.Parameter(torch.full((dim,), float(log_std_init)))

    def forward(self, h: torch.Tensor):
        loc = self.loc(h)
        return loc, self.log_std.exp().expand_as(loc)


class _Action:
    dim = 2

    def actor(self, body: TensorDictModule, hidden: int) -> ProbabilisticActor:
        raise NotImplementedError

    def to_env(self, action: torch.Tensor) -> torch.Tensor:
        return action.clamp(-1.0, 1.0)

    def init_actor(self, actor: ProbabilisticActor) -> None:
        """Set what the generic orthogonal init (mosab/agents/policy.py) leaves at zero."""

    def from_env(self, command: torch.Tensor) -> torch.Tensor:
        """The policy action whose ``to_env`` is ``command`` (clipped into the reachable
        range): the target of behaviour cloning (``bench.predictor.actor_weight``)."""
        raise ConfigError(f"behaviour cloning needs a continuous action (model.action=diffdrive_gaussian "
                          f"or diffdrive_tanh), got {type(self).__name__}; or clone no actor with pretrain.actor_weight=0")


class _Continuous(_Action):
    """``reverse=False`` (the config's default) drives forward only: the linear command
    is (v + 1) / 2 of the clipped policy action, so the policy's neutral output (0) is
    half speed ahead, not a stop, and forward and backward cannot average out into
    standing still. ``reverse=True`` is the paper's [-1, 1], and what a checkpoint
    whose config predates the key gets.

    ``linear_init`` is the initial mean of the linear action (before any squashing): forward-only,
    0 starts at half speed and 0.6 at 0.8 of full speed; what PPO learns from it is free."""

    distribution_class: type
    distribution_kwargs: dict

    def __init__(self, log_std_init: float = 0.0, reverse: bool = True, linear_init: float = 0.0, **_):
        self.log_std_init = log_std_init
        self.reverse = bool(reverse)
        self.linear_init = float(linear_init)
        if not -1.0 < self.linear_init < 1.0:
            raise ConfigError(f"model.action.linear_init must be in (-1, 1), got {linear_init}")

    def init_actor(self, actor):
        scale_param = next(m for m in actor.modules() if isinstance(m, _ScaleParam))
        with torch.no_grad():
            scale_param.loc.bias[0] = self.linear_init

    def to_env(self, action: torch.Tensor) -> torch.Tensor:
        action = action.clamp(-1.0, 1.0)
        if self.reverse:
            return action
        return torch.cat([(action[..., :1] + 1.0) * 0.5, action[..., 1:]], -1)

    def mean_action(self, loc: torch.Tensor) -> torch.Tensor:
        """The policy action the distribution centres on (what behaviour cloning fits)."""
        return loc

    def from_env(self, command):
        command = command.clamp(-1.0, 1.0)
        if self.reverse:
            return command
        return torch.cat([command[..., :1].clamp(min=0.0) * 2.0 - 1.0, command[..., 1:]], -1)

    def actor(self, body, hidden):
        head = TensorDictModule(_ScaleParam(hidden, 2, self.log_std_init), ["actor_hidden"], ["loc", "scale"])
        return ProbabilisticActor(_seq(body, head), in_keys=["loc", "scale"], out_keys=[POLICY_ACTION],
                                  distribution_class=self.distribution_class,
                                  distribution_kwargs=dict(self.distribution_kwargs),
                                  return_log_prob=True, log_prob_key=LOG_PROB)


@register("action", "diffdrive_gaussian")
class DiffDriveGaussian(_Continuous):
    """The paper: diagonal Gaussian on (v, w), state-independent std, clipped to [-1, 1]."""

    distribution_class = IndependentNormal
    distribution_kwargs = {"tanh_loc": False}


@register("action", "diffdrive_tanh")
class DiffDriveTanh(_Continuous):
    """TanhNormal on (v, w): squashed into [-1, 1] without clipping."""

    distribution_class = TanhNormal
    distribution_kwargs = {"low": -1.0, "high": 1.0}

    def mean_action(self, loc):
        return torch.tanh(loc)


@register("action", "discrete")
class Discrete(_Action):
    """Forward / turn left / turn right / backward at fixed velocities, at 10 Hz."""

    TABLE = torch.tensor([[1.0, 0.0], [0.0, 1.0], [0.0, -1.0], [-1.0, 0.0]])

    def __init__(self, linear: float = 1.0, angular: float = 1.0, **_):
        self.table = self.TABLE * torch.tensor([linear, angular])
        self.dim = len(self.TABLE)

    def actor(self, body, hidden):
        head = TensorDictModule(nn.Linear(hidden, self.dim), ["actor_hidden"], ["logits"])
        return ProbabilisticActor(_seq(body, head), in_keys=["logits"], out_keys=[POLICY_ACTION],
                                  distribution_class=OneHotCategorical, return_log_prob=True, log_prob_key=LOG_PROB)

    def to_env(self, action: torch.Tensor) -> torch.Tensor:
        return action.float() @ self.table.to(action.device)


def _seq(*modules):
    from tensordict.nn import TensorDictSequential

    return TensorDictSequential(*modules)
