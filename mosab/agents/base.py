"""The agent interface shared by the baselines and the learned agent.

An agent is batched like the task: one call acts for every env of a
:class:`~mosab.task.core.SearchTask`.  Non-learned agents read what the task
exposes as the robot's own knowledge (the semantic map, the pose, which targets
it has seen); the oracle alone reads the ground-truth waypoint by design.
"""
from __future__ import annotations

from dataclasses import fields
from typing import Protocol

import numpy as np

from mosab.errors import ConfigError


class Agent(Protocol):
    needs_observation: bool  # True: the evaluation passes task.observe() to every act()

    def reset(self, task, env_ids: np.ndarray) -> None:
        """New episodes started in ``env_ids`` (forget their per-episode state)."""

    def act(self, task, obs: dict | None) -> tuple[np.ndarray, np.ndarray | None]:
        """Actions [N, 2] in [-1, 1] (linear, angular) and the predicted waypoint
        distribution [N, B] (probabilities) or None."""


def running(task) -> np.ndarray:
    """bool [N]: envs whose episode has not ended (something wanted, within the
    step and collision budgets).  Agents skip the others: an evaluation keeps
    finished slots stepping idle until the last episode ends."""
    c = task.task_cfg
    return task.wanted.any(1) & (task.steps < c.max_steps) & (task.world.collision_count <= c.max_collisions)


def check_choice(cfg):
    """(agent node, checkpoint) of the config, exactly one of them set (cheap:
    call it before building the task)."""
    agent_cfg, checkpoint = cfg.get("agent"), cfg.get("checkpoint")
    if (agent_cfg is None) == (checkpoint is None):
        raise ConfigError("give exactly one of agent=<name> (sgolam|oracle|random) or checkpoint=<run dir or file>")
    return agent_cfg, checkpoint


def make_agent(cfg, task) -> Agent:
    """The agent of a composed config: ``agent=<name>`` (a registered
    non-learned agent, its parameters in ``conf/agent/<name>.yaml``) or
    ``checkpoint=<run dir or file>`` (a trained agent), exactly one of them."""
    from mosab import registry

    agent_cfg, checkpoint = check_choice(cfg)
    if checkpoint is not None:
        try:
            from mosab.agents.learned import load_agent
        except ModuleNotFoundError as err:
            if err.name != "mosab.agents.learned":
                raise
            raise ConfigError("checkpoint=...: trained agents land with the trainer (mosab.agents.learned)") from None
        return load_agent(cfg, task)
    from omegaconf import OmegaConf

    params = OmegaConf.to_container(agent_cfg, resolve=True)
    name = params.pop("name", None)
    if name is None:
        raise ConfigError("the agent config needs a `name` key (the registered agent)")
    return registry.get("agent", name)(task, seed=int(cfg.seed), **params)


def parse_params(cls, params: dict, agent: str):
    """An agent's parameter dataclass from its config node: unknown keys and
    values of the wrong type are errors that name the key."""
    types = {f.name: f.type for f in fields(cls)}
    unknown = sorted(set(params) - set(types))
    if unknown:
        raise ConfigError(f"agent={agent}: unknown parameter(s) {', '.join(unknown)}; known: {', '.join(sorted(types))}")
    out = {}
    for key, value in params.items():
        kind = {"int": int, "float": float, "bool": bool}.get(str(types[key]))
        try:
            if kind is not None and (isinstance(value, bool) != (kind is bool) or
                                     (kind is int and float(value) != int(value))):
                raise ValueError
            out[key] = kind(value) if kind is not None else value
        except (TypeError, ValueError):
            raise ConfigError(f"agent={agent}: {key} must be {types[key]}, got {value!r}") from None
    return cls(**out)
