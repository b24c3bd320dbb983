"""The shipped agents (checkpoints/): each loads with today's code, acts, and has its
config and card beside it; all of them fit the release's 30 MB."""
from __future__ import annotations

import numpy as np
import pytest

from mosab.agents import checkpoint_io
from mosab.agents.learned import LearnedAgent
from mosab.precision import eval_bf16
from mosab.task.core import StateInputs, build_task

SHIPPED = sorted(checkpoint_io.shipped_dir().glob("*.pt"))


def test_the_release_ships_its_learned_arms_within_30_mb():
    names = {p.stem for p in SHIPPED}
    assert {"ours", "map_only", "goal_prediction", "no_grad_flow"} <= names
    assert sum(p.stat().st_size for p in SHIPPED) <= 30 * 2**20


@pytest.mark.parametrize("path", SHIPPED, ids=lambda p: p.stem)
def test_a_shipped_agent_loads_and_acts_with_todays_code(path):
    st = checkpoint_io.load(path)
    cfg = checkpoint_io.config(st)
    assert path.with_suffix(".yaml").is_file() and f"checkpoint={path.stem}" in path.with_suffix(".md").read_text()
    task = build_task(cfg, num_envs=2)  # its own obs and task settings, with today's defaults for newer keys
    agent = LearnedAgent(checkpoint_io.load_model(st, task), bf16=eval_bf16("auto", cfg.train.bf16),
                         inputs=StateInputs.of(cfg.model))  # the state inputs it was trained with (a target slot)
    agent.reset(task, np.arange(2))
    action, pred = agent.act(task, task.observe())
    assert action.shape == (2, 2) and np.isfinite(action).all() and (np.abs(action) <= 1).all()
    if pred is not None:  # a head: a distribution over the direction bins
        assert pred.shape == (2, task.num_bins) and np.allclose(pred.sum(1), 1, atol=1e-3)
