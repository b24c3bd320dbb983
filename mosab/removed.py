"""Saved configs (a checkpoint's, a run folder's, a report's records) as today's code
reads them: :func:`saved_config`, the one reader every loader goes through.

A config saved by an older mosab may lack keys added since: each reads as its default
(``conf/``, as the saved config's group choices compose it), or, where that default is
not what every run before the key did, as :data:`ADDED` says.

Switches taken out of mosab on 2026-12-21, after measurements showed they did not help
(docs/experiments.md; 68f4730 is the last commit that has them): a saved config that
holds one at its old default reads as if it never had it; any other value is refused
with a one-line error naming the key: that agent needs the code it was trained with.
"""
from __future__ import annotations

import copy
import functools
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
    "bench.predictor.save": None,  # the clone is written by `mosab pretrain` now
}
#: dotted key -> what every run before the key had, where that is not today's default
ADDED = {
    "eval.pick": "best",  # 4887f3a, 2026-12-16: a run folder's best checkpoint
    "model.action.reverse": True,  # 2962690, 2026-12-16: the paper's [-1, 1] linear command
    # the switches of the method's recipe, added off (today's defaults are the method)
    "model.target_hint": False,  # d282f00, 2026-12-20
    "train.actor_warmup_updates": 0,  # ea8e0c2, 2026-12-20
    "train.lr_schedule": "constant",  # dcc0eb3, 2026-12-21
    "train.head_augment": "none",  # a9a5593, 2026-12-21
    # 3692632, 2026-12-13: the head read every slot it may, the previous action too
    "model.head.state_slots": ["pred_history", "pose_var", "pred_circvar", "collision", "collision_recent",
                               "prev_action", "goal"],
}
#: the keys that name a group option's component (scenes: the source)
IDENTITY = ("name", "source")
_MISSING = object()


def _get(tree: dict, key: str):
    for part in key.split("."):
        if not isinstance(tree, dict) or part not in tree:
            return _MISSING
        tree = tree[part]
    return tree


def _set(tree: dict, key: str, value) -> None:
    *parents, leaf = key.split(".")
    for part in parents:
        tree = tree.setdefault(part, {})
    tree[leaf] = value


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


def _identity(node):
    return next((node[k] for k in IDENTITY if k in node), None) if isinstance(node, dict) else None


@functools.cache
def _conf() -> tuple[dict, dict]:
    """(the base config: conf/config.yaml with its default group options, no preset;
    (dotted node, identity) -> that node as a group option of conf/ writes it)."""
    from importlib.resources import files

    from omegaconf import OmegaConf

    conf = files("mosab.conf")
    load = lambda path: OmegaConf.to_container(OmegaConf.load(path), resolve=False)  # noqa: E731
    top = load(conf / "config.yaml")
    base = {k: v for k, v in top.items() if k not in ("defaults", "hydra")}
    nodes: dict = {}
    for entry in top["defaults"]:
        group, choice = next(iter(entry.items())) if isinstance(entry, dict) else (entry, None)
        if group == "preset" or not (conf / group).is_dir():  # _self_, and the presets of the global package
            continue
        for path in sorted(p for p in (conf / group).iterdir() if p.name.endswith(".yaml")):
            header = path.read_text().split("\n", 1)[0]
            package = header.split("@package", 1)[1].strip() if "@package" in header else group
            option = load(path)
            for key, node in _nodes(option, package):
                nodes.setdefault((key, _identity(node)), node)
            if path.name == f"{choice}.yaml":
                _set(base, package, option)
    return base, nodes


def _nodes(node, key: str):
    """(dotted key, node) of every mapping under ``node`` that names its component."""
    if isinstance(node, dict):
        if _identity(node) is not None:
            yield key, node
        for k, v in node.items():
            yield from _nodes(v, f"{key}.{k}")


def defaults(tree: dict) -> dict:
    """The base config for the config ``tree``: where ``tree`` chose another group option
    (a node naming another component), that option's node."""
    base, nodes = _conf()
    out = copy.deepcopy(base)
    for key in sorted({k for k, _ in nodes}, key=len):  # a node before the nodes inside it
        saved = _get(tree, key)
        if isinstance(saved, dict) and _identity(saved) != _identity(_get(out, key)):
            _set(out, key, copy.deepcopy(nodes.get((key, _identity(saved)), {})))
    return out


def _merge(base: dict, over: dict) -> dict:
    for key, value in over.items():
        base[key] = _merge(base[key], value) if isinstance(value, dict) and isinstance(base.get(key), dict) else value
    return base


def saved_config(cfg, source: str, keep_changed: bool = False):
    """The saved config ``cfg`` (a dict or an OmegaConf config, returned as such) over its
    :func:`defaults`, without the removed keys; a ConfigError naming ``source`` and the key
    where one holds another value than its old default (with ``keep_changed``, for a reader
    that never runs the config, such as a report: that key kept, to be shown)."""
    from omegaconf import DictConfig, OmegaConf

    is_omega = isinstance(cfg, DictConfig)
    tree = OmegaConf.to_container(cfg, resolve=False) if is_omega else cfg
    bad = changed(tree)
    if bad and not keep_changed:
        key, value = next(iter(bad.items()))
        shown = json.dumps(value) if value is None or isinstance(value, bool) else value
        raise ConfigError(f"{source} was trained with {key}={shown}, a switch removed on {REMOVED_ON} "
                          f"(see docs/experiments.md); use mosab at commit {LAST_COMMIT} for it")
    tree = drop(tree, keep_changed)
    base = defaults(tree)
    for key, old in ADDED.items():
        if _get(tree, key) is _MISSING and _get(base, key) is not _MISSING:
            _set(base, key, copy.deepcopy(old))
    out = _merge(base, tree)
    return OmegaConf.create(out) if is_omega else out
