"""A job's values are checked once, when it starts (mosab/guard.py): the tables name real
keys, the shipped configurations pass, and each bad value is refused in one line."""
from __future__ import annotations

from pathlib import Path

import pytest
from omegaconf import OmegaConf

from conftest import config_error, job_config
from mosab import guard

ABLATIONS = sorted(p.stem for p in (Path(__file__).resolve().parents[1] / "conf" / "ablation").glob("*.yaml"))
PRESETS = sorted(p.stem for p in (Path(__file__).resolve().parents[1] / "conf" / "preset").glob("*.yaml"))


def test_every_key_of_the_tables_is_a_key_of_a_composed_config():
    """A misspelt key would never be checked: each is in the config of some group choice."""
    def keys(node, prefix=""):
        for k, v in node.items():
            yield prefix + k
            if isinstance(v, dict):
                yield from keys(v, f"{prefix}{k}.")

    known = {k for o in ((), ("curriculum=constant",), ("+ablation=sgolam",))
             for k in keys(OmegaConf.to_container(job_config(*o), resolve=False))}
    assert sorted((set(guard.RANGES) | set(guard.CHOICES)) - known) == []
    assert set(guard.SAID) <= set(guard.CHOICES)


@pytest.mark.parametrize("overrides", [(f"+ablation={a}", "preset=cpu") for a in ABLATIONS]
                         + [("+ablation=ours", f"preset={p}") for p in PRESETS], ids=" ".join)
def test_the_shipped_ablations_and_presets_pass(overrides):
    guard.check_types(job_config(*overrides))


BAD = {  # overrides -> the error (the messages the components gave before the checks moved here)
    "eval.episodes_per_scene=0": "eval.episodes_per_scene must be >= 1, got 0",
    "eval.action_scale=1.5": "eval.action_scale must be in (0, 1], got 1.5",
    "eval.k=9": "eval.k must be in 1..6 (null: spread over task.k_min..k_max), got 9",
    "eval.stuck_m=far": "eval.stuck_m must be a number > 0, got 'far'",
    "eval.num_envs=0": "eval.num_envs must be >= 1, got 0",
    "export.format=tflite": "export.format='tflite' is not supported; use export.format=torch_export or checkpoint",
    "export.action_scale=0": "export.action_scale must be in (0, 1], got 0",
    "export.inflate_m=-0.1": "export.inflate_m must be >= 0, got -0.1",
    "train.lr_schedule=cosine": "train.lr_schedule must be one of constant, linear, got 'cosine'",
    "train.head_augment=flip": "train.head_augment must be one of none, mirror, rot90, mirror_rot90, got 'flip'",
    "train.actor_warmup_updates=-1": "train.actor_warmup_updates must be >= 0 updates (0: off), got -1",
    "train.bf16=yes": "train.bf16 must be auto, true or false, got 'yes'",
    "eval.bf16=1": "eval.bf16 must be auto, true or false, got 1",
    "train.total_steps=100": "train.total_steps=100 is below one rollout (32768 env steps)",
    "+train.task={history:8}": "train.task cannot set history: it overrides the training episodes'",
    "model.fusion=middle": "model.fusion must be 'late' or 'early', got 'middle'",
    "model.head.mapped_weight=0": "model.head.mapped_weight must be > 0, got 0",
    "model.action.linear_init=1": "model.action.linear_init must be in (-1, 1), got 1",
    "model.head.state_slots=[direction]": "model.head.state_slots: 'direction' not allowed; the head may read",
    "model.encoder.coarse=null model.encoder.fine=null": "model: at least one of the coarse and fine encoders",
    "model.head.name=bogus": "unknown head 'bogus'; registered heads: goal_polar, none, waypoint_bins",
    "curriculum.gate=some": "curriculum.gate must be 'all' (the paper) or 'gt', got 'some'",
    "curriculum.start=0.9": "curriculum: need 0 <= start <= cap <= 1, got 0.9, 0.72",
    "curriculum=constant curriculum.p=1.5": "curriculum.p must be in [0, 1], got 1.5",
    "bench.sb3_vec=threads": "bench.sb3_vec must be one of auto, dummy, subproc, got 'threads'",
    "bench.predictor.budget=huge": "bench.predictor.budget must be one of tiny, default, large, got 'huge'",
    "bench.predictor.actor_min_linear=1": "bench.predictor.actor_min_linear must be in [0, 1) (a fraction",
    "bench.predictor.relabel_steps=0": "bench.predictor.relabel_steps must be >= 1 (env steps per env), got 0",
    "bench.predictor.actor_weight=1 bench.predictor.behaviour=random":
        "bench.predictor.actor_weight clones the behaviour's actions: use behaviour=sgolam or oracle, got random",
}


@pytest.mark.parametrize("overrides", BAD)
def test_a_bad_value_is_refused_in_one_line_naming_it(overrides):
    error = config_error(*overrides.split())
    assert error.startswith(BAD[overrides]) and "\n" not in error


def test_what_a_command_needs_is_checked_for_that_command_only():
    assert config_error(command="export") == "mosab export needs checkpoint=<run dir, checkpoint file or shipped name>"
    assert config_error("what=adaptation", command="bench").startswith("mosab bench adaptation needs checkpoint=")
    assert config_error("what=predictor", "head=goal_polar", command="bench") == \
        "bench predictor scores the 12-bin label: needs head=waypoint_bins, got goal_polar"
    for command in ("eval", "show"):  # a training budget below one rollout is no evaluation's concern
        guard.check_types(job_config("train.total_steps=100", command=command))
    guard.check_types(job_config("model.head.name=bogus", command="report"))  # a report builds no component
