"""A saved config (a checkpoint's, a run folder's) as today's code reads it: keys added
since read as the defaults of the group options it chose, or as what runs before them did."""
from __future__ import annotations

from pathlib import Path

import pytest
import torch
import yaml
from omegaconf import OmegaConf

from conftest import job_config
from mosab.errors import ConfigError
from mosab.removed import ADDED, drop, saved_config

CHECKPOINTS = sorted((Path(__file__).resolve().parents[1] / "checkpoints").glob("*.pt"))


def _flat(node, prefix=""):
    out = {}
    for k, v in node.items():
        if isinstance(v, dict) and v:
            out.update(_flat(v, f"{prefix}{k}."))
        else:
            out[prefix + k] = v
    return out


def test_a_composed_config_reads_as_itself():
    for overrides in ((), ("+ablation=map_only", "preset=cpu"), ("+ablation=goal_prediction",), ("+ablation=sgolam",),
                      ("scenes=mix", "encoder=keypoints", "action=discrete", "curriculum=linear")):
        tree = OmegaConf.to_container(job_config(*overrides), resolve=False)
        assert saved_config(tree, "run") == tree


def test_a_missing_key_reads_as_the_default_of_the_option_the_config_chose():
    tree = OmegaConf.to_container(job_config("+ablation=goal_prediction", "preset=cpu"), resolve=False)
    for key in ("kappa", "hidden"):
        del tree["model"]["head"][key]
    del tree["model"]["encoder"]["coarse"]["channels"]
    del tree["train"]["head_augment"]
    got = saved_config(tree, "run")
    assert got["model"]["head"]["kappa"] == 4.0 and got["model"]["head"]["hidden"] == [256, 128]  # goal_polar's
    assert "mapped_weight" not in got["model"]["head"]  # waypoint_bins' (the base's) is not goal_polar's key
    assert got["model"]["encoder"]["coarse"] == {"name": "small_cnn", "channels": 32}  # not resnet18's keys
    assert got["train"]["head_augment"] == "none" and got["obs"]["coarse_px"] == 64  # the saved values stay
    sgolam = OmegaConf.to_container(job_config("+ablation=sgolam"), resolve=False)
    del sgolam["agent"]["follower"]["turn_deg"]
    assert saved_config(sgolam, "run")["agent"]["follower"]["turn_deg"] == 20.0


def test_a_key_added_since_reads_as_what_runs_before_it_did():
    for overrides in ((), ("+ablation=map_only",), ("action=diffdrive_tanh",)):
        tree = OmegaConf.to_container(job_config(*overrides), resolve=False)
        for key in ADDED:
            *parents, leaf = key.split(".")
            node = tree
            for part in parents:
                node = node[part]
            del node[leaf]
        got = _flat(saved_config(tree, "run"))
        assert {k: got[k] for k in ADDED} == ADDED
    assert "reverse" not in saved_config({"model": {"action": {"name": "discrete"}}}, "run")["model"]["action"]


def test_a_removed_switch_off_its_old_default_is_refused_or_for_a_report_kept():
    tree = {"train": {"head_replay": 4}}
    with pytest.raises(ConfigError, match="old.pt was trained with train.head_replay=4, a switch removed on"):
        saved_config(tree, "old.pt")
    assert saved_config(tree, "old.pt", keep_changed=True)["train"]["head_replay"] == 4
    assert "head_replay" not in saved_config({"train": {"head_replay": 0}}, "old.pt")["train"]


@pytest.mark.parametrize("path", CHECKPOINTS, ids=lambda p: p.stem)
def test_a_shipped_agents_config_keeps_every_value_it_holds(path):
    """Only keys it lacks are added, each as the agent's code read it (the model loads: test_shipped)."""
    tree = yaml.safe_load(torch.load(path, map_location="cpu", weights_only=True)["config"])
    raw, got = _flat(drop(tree)), _flat(saved_config(tree, str(path)))
    assert {k: got[k] for k in raw} == raw
