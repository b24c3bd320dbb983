"""Config keys of switches taken out of mosab on 2026-12-21, after measurements showed
they did not help (docs/experiments.md); 68f4730 is the last commit that has them.

A saved config (a checkpoint's, a run folder's) that holds one of them at its old
default reads as if it never had it; any other value is refused with a one-line
error naming the key: that agent needs the code it was trained with.
"""
from __future__ import annotations

import copy
import json

from mosab.errors import ConfigError

REMOVED_ON, LAST_COMMIT = "2026-12-21", "68f4730"

#: dotted key -> the value every run without the switch had
REMOVED = {
    "model.direction_filter_s": 0.0,
    "model.history_frame": "made",
    "model.frontier_hint": False,
    "model.frontier_metric": "line",
    "model.mapped_direction": False,
    "model.critic_privileged": False,
    "model.critic_map_grad": True,
    "model.head.encoder": "shared",
    "eval.mapped_direction": False,
    "train.head_replay": 0,
    "train.head_labels": "rollout",
    "train.head_mirror": False,
    "task.reward_explore": 0.0,
    "task.reward_distance": "signed",
    "task.gt_kappa": None,
    "bench.predictor.relabel_turns": False,
}
_MISSING = object()


def _get(tree: dict, key: str):
    for part in key.split("."):
        if not isinstance(tree, dict) or part not in tree:
            return _MISSING
        tree = tree[part]
    return tree


def changed(tree: dict) -> dict:
    """The removed keys the config ``tree`` (nested dicts) holds at another value than their old default."""
    return {k: v for k, default in REMOVED.items() if (v := _get(tree, k)) is not _MISSING and v != default}


def drop(tree: dict, keep_changed: bool = False) -> dict:
    """A copy of ``tree`` without the removed keys (with ``keep_changed``: only those at their old default)."""
    out = copy.deepcopy(tree)
    keep = changed(tree) if keep_changed else {}
    for key in REMOVED:
        *parents, leaf = key.split(".")
        node = _get(out, ".".join(parents)) if parents else out
        if isinstance(node, dict) and leaf in node and key not in keep:
            del node[leaf]
    return out


def check(cfg, source: str):
    """``cfg`` (a dict or an OmegaConf config, returned as such) without the removed keys;
    a ConfigError naming ``source`` and the key where one holds another value than its old default."""
    from omegaconf import DictConfig, OmegaConf

    is_omega = isinstance(cfg, DictConfig)
    tree = OmegaConf.to_container(cfg, resolve=False) if is_omega else cfg
    bad = changed(tree)
    if bad:
        key, value = next(iter(bad.items()))
        shown = json.dumps(value) if value is None or isinstance(value, bool) else value
        raise ConfigError(f"{source} was trained with {key}={shown}, a switch removed on {REMOVED_ON} "
                          f"(see docs/experiments.md); use mosab at commit {LAST_COMMIT} for it")
    out = drop(tree)
    return OmegaConf.create(out) if is_omega else out
