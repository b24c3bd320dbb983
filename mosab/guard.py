"""Guards of the composed config: what it may make Hydra run, its values, and
Hydra's errors as one line.

mosab never instantiates objects from configs (components are chosen by
registered name), but Hydra does: it instantiates ``hydra.callbacks.*`` by their
``_target_`` and hands ``hydra.job_logging``/``hydra_logging`` to
``logging.config.dictConfig``, which calls the ``class``/``()`` it names.  So a
YAML file or an override could run ``os.system``.  :func:`trusted_targets` checks
every composed config before Hydra uses it: callbacks must be Hydra
``Callback`` classes from mosab or Hydra, logging may only name ``logging.*``
classes, launchers and sweepers must come from Hydra's plugins, and
``_target_`` appears nowhere else.

:func:`check_types` checks a job's values once, when it starts (mosab/cli.py), so
that no component meets a bad one: each of the kind the base ``conf/config.yaml``
gives it, then the tables below (:data:`RANGES`, :data:`CHOICES`) and the
:data:`RULES` over several keys; every error is one line naming the key.
"""
from __future__ import annotations

import contextlib
import importlib
import re

from mosab.errors import ConfigError

#: where a ``hydra.callbacks.<name>._target_`` may point
CALLBACK_MODULES = ("mosab.", "hydra.")
#: nodes whose ``_target_`` Hydra instantiates as a plugin, and where it may point
_PLUGINS = ("hydra.launcher", "hydra.sweeper")
PLUGIN_MODULES = ("hydra_plugins.", "hydra._internal.core_plugins.")
#: key -> its range as the error states it: ``>= 1``, ``> 0``, ``0..1`` or an interval ``in (0, 1]``,
#: with words around it (a key the config lacks, or null, is not checked)
RANGES = {"train.total_steps": ">= 1", "train.rollout_steps": ">= 1", "train.minibatch": ">= 2",
          "train.epochs": ">= 1", "train.lr": "> 0", "train.adam_eps": "> 0", "train.clip": "> 0",
          "train.max_grad_norm": "> 0", "train.gamma": "0..1", "train.gae_lambda": "0..1", "train.threads": ">= 1",
          "train.eval_every": ">= 0", "train.checkpoint_every": ">= 1", "train.keep_checkpoints": ">= 0",
          "train.actor_warmup_updates": ">= 0 updates (0: off)",
          "eval.episodes_per_scene": ">= 1", "eval.action_scale": "in (0, 1]", "eval.figures": ">= 0",
          "eval.num_envs": ">= 1", "eval.stuck_window_s": "a number > 0", "eval.stuck_m": "a number > 0",
          "model.head.mapped_weight": "> 0", "model.action.linear_init": "in (-1, 1)", "curriculum.p": "in [0, 1]",
          "bench.predictor.actor_weight": ">= 0 (0: no behaviour cloning)",
          "bench.predictor.actor_min_linear": "in [0, 1) (a fraction of full speed)",
          "bench.predictor.relabel_steps": ">= 1 (env steps per env)", "bench.pretrain_share": "in (0, 1]",
          "pretrain.num_envs": ">= 1", "pretrain.steps": ">= 1", "pretrain.stride": ">= 1", "pretrain.epochs": ">= 1",
          "pretrain.lr": "> 0", "pretrain.actor_weight": ">= 0 (0: no behaviour cloning)",
          "pretrain.actor_min_linear": "in [0, 1) (a fraction of full speed)",
          "export.action_scale": "in (0, 1]", "export.temperature": "> 0", "export.inflate_m": ">= 0"}
#: the symmetries an augmentation draws from (mosab/agents/mirror.py)
AUGMENTS = ("none", "mirror", "rot90", "mirror_rot90")
#: key -> the values it may take, or the registry kind whose registered names it may take
CHOICES = {"train.lr_schedule": ("constant", "linear"), "train.head_augment": AUGMENTS,
           "train.bf16": ("auto", True, False, "true", "false"), "eval.bf16": ("auto", True, False, "true", "false"),
           "eval.pick": ("best", "latest"), "model.fusion": ("late", "early"), "curriculum.gate": ("all", "gt"),
           "bench.sb3_vec": ("auto", "dummy", "subproc"),
           "bench.predictor.behaviour": ("sgolam", "oracle", "random", "checkpoint"),
           "bench.predictor.budget": ("tiny", "default", "large"), "bench.predictor.augment": AUGMENTS,
           "pretrain.augment": AUGMENTS, "pretrain.teacher": "agent",
           "export.format": ("torch_export", "checkpoint"),
           "model.head.name": "head", "model.action.name": "action", "curriculum.name": "curriculum",
           "grad_stop.name": "grad_stop", "agent.name": "agent", "scenes.source": "scene_source"}
#: the error of a CHOICES key that says more than "<key> must be one of <values>, got <value>"
SAID = {"train.bf16": "{key} must be auto, true or false, got {value!r}",
        "eval.bf16": "{key} must be auto, true or false, got {value!r}",
        "eval.pick": "{key}={value!r} is not a checkpoint of a run folder; use one of {allowed}",
        "model.fusion": "{key} must be 'late' or 'early', got {value!r}",
        "curriculum.gate": "{key} must be 'all' (the paper) or 'gt', got {value!r}",
        "export.format": "{key}={value!r} is not supported; use {key}={either}"}
#: commands whose jobs build no component: their config's component names are not looked up
#: (the registry imports every component, torch and all)
NO_COMPONENTS = ("report",)


def check_config(cfg) -> None:
    """Refuse a composed config that names a callable mosab does not trust."""
    from omegaconf import OmegaConf

    tree = OmegaConf.to_container(cfg, resolve=False)  # unresolved: runtime values are not set yet
    hydra_node = tree.get("hydra") or {}
    for name, params in (hydra_node.get("callbacks") or {}).items():
        _check_callback(f"hydra.callbacks.{name}", params)
    for path, key, value in _walk(tree, "", ("hydra.callbacks",)):
        if key == "_target_" and path in _PLUGINS and not str(value).startswith(PLUGIN_MODULES):
            raise ConfigError(f"{path}._target_={value!r}: a launcher or sweeper must be a Hydra plugin "
                              f"({_any(PLUGIN_MODULES)}); choose one with {path.replace('.', '/')}=<name>")
        if key == "_target_" and path not in _PLUGINS:
            raise ConfigError(f"{path}._target_={value!r}: mosab never instantiates objects from a config; "
                              f"remove the key (components are chosen by registered name, see `mosab list`)")
        logging_node = path.startswith(("hydra.job_logging", "hydra.hydra_logging"))
        if logging_node and (key == "()" or (key == "class" and not str(value).startswith("logging."))):
            raise ConfigError(f"{path}.{key}={value!r}: logging configs may only name logging.* classes")


def _check_callback(path: str, params) -> None:
    from hydra.experimental.callback import Callback

    target = str(params.get("_target_", "")) if isinstance(params, dict) else ""
    nested = any(k == "_target_" and p != path for p, k, _ in _walk(params, path, ()))
    ok = target.startswith(CALLBACK_MODULES) and not nested
    if ok:
        module, _, name = target.rpartition(".")
        try:
            cls = getattr(importlib.import_module(module), name)
            ok = isinstance(cls, type) and issubclass(cls, Callback)
        except (ImportError, AttributeError):
            ok = False
    if not ok:
        raise ConfigError(f"{path}: _target_={target!r} is not allowed; a callback must be a Hydra Callback class "
                          f"from {_any(CALLBACK_MODULES)} with no nested _target_")


def _any(prefixes: tuple[str, ...]) -> str:
    return " or ".join(m + "*" for m in prefixes)


def _walk(node, path: str, skip: tuple[str, ...]):
    """(parent path, key, value) of every entry under ``node``, except the ``skip`` subtrees."""
    items = node.items() if isinstance(node, dict) else enumerate(node) if isinstance(node, list) else ()
    for key, value in items:
        sub = f"{path}.{key}" if path else str(key)
        if sub in skip:
            continue
        yield path, str(key), value
        yield from _walk(value, sub, skip)


def check_types(cfg) -> None:
    """Refuse a value of another kind than the base config's, then one that breaks
    :data:`RANGES`, :data:`CHOICES` or a :data:`RULES` entry."""
    from omegaconf import OmegaConf

    for key, want in _walk_leaves(_base(), ""):
        if want is None or isinstance(want, (str, list)):
            continue  # nullable, free-form or an interpolation
        got = OmegaConf.select(cfg, key, default=None)
        if got is None:
            continue
        if isinstance(want, dict):
            ok, kind = OmegaConf.is_dict(got), "a mapping"
        elif isinstance(want, bool):
            ok, kind = isinstance(got, bool), "true or false"
        else:
            number = isinstance(got, (int, float)) and not isinstance(got, bool)
            whole = isinstance(want, int)  # an int key takes 1e6 but not 2.5
            ok, kind = number and (not whole or float(got).is_integer()), "an integer" if whole else "a number"
        if not ok:
            default = f" (default {want})" if kind in ("an integer", "a number") else ""
            raise ConfigError(f"{key} must be {kind}{default}, got {got!r}")
    value = lambda key: _value(cfg, key)  # noqa: E731
    for key, spec in RANGES.items():
        got = value(key)
        if got is not None and not _in_range(got, spec):
            raise ConfigError(f"{key} must be {spec}, got {got!r}")
    components = value("command") not in NO_COMPONENTS
    for key, allowed in CHOICES.items():
        got = value(key)
        if got is None:
            continue
        if isinstance(allowed, str):
            if components:
                from mosab import registry

                registry.get(allowed, str(got))  # its error lists the registered names
        elif not any(got == a and type(got) is type(a) for a in allowed):  # True is not 1
            said = SAID.get(key, "{key} must be one of {allowed}, got {value!r}")
            raise ConfigError(said.format(key=key, value=got, allowed=", ".join(map(str, allowed)),
                                          either=" or ".join(map(str, allowed))))
    for rule in RULES:
        error = rule(value)
        if error:
            raise ConfigError(error)


def _value(cfg, key: str):
    """The value at ``key`` (None where the config lacks it), mappings and lists as plain containers."""
    from omegaconf import OmegaConf

    got = OmegaConf.select(cfg, key, default=None)
    return OmegaConf.to_container(got, resolve=True) if OmegaConf.is_config(got) else got


_NUM = r"(-?\d+(?:\.\d+)?)"


def _in_range(value, spec: str) -> bool:
    """Whether the number ``value`` lies in the :data:`RANGES` ``spec``."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        return False
    if m := re.search(rf"([\[(])\s*{_NUM},\s*{_NUM}\s*([\])])", spec):
        lo, hi = float(m[2]), float(m[3])
        return (lo <= value if m[1] == "[" else lo < value) and (value <= hi if m[4] == "]" else value < hi)
    if m := re.search(rf"{_NUM}\.\.{_NUM}", spec):
        return float(m[1]) <= value <= float(m[2])
    op, bound = re.search(rf"(>=|>)\s*{_NUM}", spec).groups()
    return value >= float(bound) if op == ">=" else value > float(bound)


# Rules over several keys: each gets ``value(key)`` and returns its error, or None.

#: task keys that shape the model: the training episodes cannot differ from the evaluations' in these
MODEL_TASK_KEYS = ("num_categories", "history")


def _task_errors(t: dict) -> list[str]:
    fixed, n = t["fixed_k"], t["num_categories"]
    checks = [
        (n >= 1, "num_categories must be >= 1"),
        (1 <= t["k_min"] <= t["k_max"], "need 1 <= k_min <= k_max"),
        (t["k_max"] <= n, f"k_max={t['k_max']} exceeds the {n} target categories; set task.k_max <= {n}"),
        (fixed is None or 1 <= fixed <= n, f"fixed_k must be in 1..{n}, got {fixed}"),
        (t["min_start_dist_m"] >= 0 and t["min_target_sep_m"] >= 0, "placement distances must be >= 0"),
        (t["found_dist_m"] > 0, "found_dist_m must be > 0"),
        (t["found_metric"] in ("euclidean", "geodesic"), "found_metric must be 'euclidean' or 'geodesic'"),
        (t["max_collisions"] >= 0 and t["max_steps"] >= 1, "max_collisions >= 0 and max_steps >= 1"),
        (t["history"] >= 1, "history must be >= 1"),
        (t["direction_label"] in ("waypoint", "goal"), "direction_label must be 'waypoint' or 'goal'"),
    ]
    return [msg for ok, msg in checks if not ok]


def task_episodes(value) -> str | None:
    """The episodes of ``task``, and of ``train.task`` and ``eval.task`` over it."""
    over = value("train.task")
    if over is not None and not isinstance(over, dict):
        return f"train.task must map task keys to values, e.g. {{k_max: 6}}, got {over!r}"
    task = value("task")
    known = set(task) - set(MODEL_TASK_KEYS)
    bad = sorted(set(over or {}) - known)
    if bad:
        return (f"train.task cannot set {', '.join(bad)}: it overrides the training episodes' "
                f"{', '.join(sorted(known))}; set the model's {', '.join(MODEL_TASK_KEYS)} in task")
    for t in (task, {**task, **(over or {})}, {**task, **(value("eval.task") or {})}):
        try:
            errors = _task_errors(t)
        except (TypeError, KeyError) as err:  # a value of eval.task of another kind, or a key it lacks
            return f"task config: {err}"
        if errors:
            return f"task config: {errors[0]}"
    return None


def world_and_crops(value) -> str | None:
    """The world's sizes, robot, camera and label; the crops' sizes."""
    w, o = value("world"), value("obs")
    r, cam, g = w["robot"], w["camera"], w["geodesic"]
    checks = [
        (w["num_envs"] >= 1, "num_envs must be >= 1"),
        (w["cell_m"] > 0, "cell_m must be > 0"),
        (w["max_goals"] >= 1, "max_goals must be >= 1"),
        (r["radius_m"] >= 0, "robot.radius_m must be >= 0"),
        (r["max_linear_mps"] > 0 and r["max_angular_rps"] > 0,
         f"robot velocities must be > 0, got robot.max_linear_mps={float(r['max_linear_mps'])}, "
         f"max_angular_rps={float(r['max_angular_rps'])}"),
        (r["control_hz"] > 0 and r["substeps"] >= 1, "control_hz > 0 and substeps >= 1"),
        (cam["num_rays"] >= 2, "camera.num_rays must be >= 2"),
        (0 < cam["fov_deg"] < 360, "camera.fov_deg must be in (0, 360)"),
        (0 <= cam["min_range_m"] < cam["max_range_m"], "0 <= camera.min_range_m < max_range_m"),
        (g["connectivity"] in (8, 16), "geodesic.connectivity must be 8 or 16"),
        (g["num_bins"] >= 2, "geodesic.num_bins must be >= 2"),
        (g["label"] in ("sight", "grid"), f"geodesic.label must be 'sight' or 'grid', got {g['label']!r}"),
        (g["sight_horizon_m"] > 0, "geodesic.sight_horizon_m must be > 0"),
    ]
    bad = next((msg for ok, msg in checks if not ok), None)
    if bad:
        return f"world config: {bad}"
    if min(o["coarse_px"], o["fine_px"]) < 8 or min(o["coarse_m"], o["fine_m"]) <= 0:
        return "obs: crop sizes must be >= 8 px and extents > 0 m"
    return None


def model_parts(value) -> str | None:
    """An encoder at all, the state slots the head reads, the paper curriculum's bounds."""
    from mosab.task.state import HEAD_SLOTS

    if all(value(f"model.encoder.{part}.name") in (None, "none") for part in ("coarse", "fine")):
        return "model: at least one of the coarse and fine encoders is needed"
    slots = value("model.head.state_slots")
    bad = [n for n in slots if n not in HEAD_SLOTS]
    if bad:
        return (f"model.head.state_slots: {', '.join(map(repr, bad))} not allowed; the head may read "
                f"{', '.join(HEAD_SLOTS)} (never the direction input)")
    if "target" in slots and not value("model.target_hint"):
        return "model.head.state_slots names target, which the state has only with model.target_hint=true"
    c = value("curriculum")
    if "cap" in c and not 0 <= c["start"] <= c["cap"] <= 1:
        return f"curriculum: need 0 <= start <= cap <= 1, got {c['start']}, {c['cap']}"
    return None


def what_runs(value) -> str | None:
    """What the job's command needs: a behaviour that can be cloned or relabelled, a checkpoint
    and a head for the benchmarks and exports that read one, a training budget of at least one
    rollout, and the blocks a study arm evaluates."""
    command, what, checkpoint = value("command"), value("what"), value("checkpoint")
    learned = value("agent") is None and not value("shipped")
    behaviour, head = value("bench.predictor.behaviour"), value("model.head.name")
    if value("bench.predictor.actor_weight") and behaviour in ("random", "checkpoint"):
        return (f"bench.predictor.actor_weight clones the behaviour's actions: use behaviour=sgolam or "
                f"oracle, got {behaviour}")
    if value("bench.predictor.relabel") is not None and behaviour not in ("sgolam", "oracle"):
        return (f"bench.predictor.relabel labels a checkpoint's states with the behaviour's commands: use "
                f"behaviour=sgolam or oracle, got {behaviour}")
    if command == "bench" and what == "predictor":
        if behaviour == "checkpoint" and checkpoint is None:
            return "bench.predictor.behaviour=checkpoint needs checkpoint=<run dir or file>"
        if head != "waypoint_bins":
            return f"bench predictor scores the 12-bin label: needs head=waypoint_bins, got {head}"
    if command == "bench" and what == "adaptation" and checkpoint in (None, ""):
        return "mosab bench adaptation needs checkpoint=<run dir or checkpoint file>"
    if command == "export" and checkpoint in (None, ""):
        return "mosab export needs checkpoint=<run dir, checkpoint file or shipped name>"
    if (value("model.init") == "pretrain" or command == "pretrain") and head == "none" \
            and not value("pretrain.actor_weight"):
        return "with head=none the clone is the encoder and the actor: set pretrain.actor_weight > 0 (or model.init=null)"
    if command == "train" and learned:
        per_update = value("world.num_envs") * value("train.rollout_steps")
        if value("train.total_steps") < per_update:
            return f"train.total_steps={value('train.total_steps')} is below one rollout ({per_update} env steps)"
    if command == "train" and value("eval.after_train"):
        return _splits(value("eval.splits"))
    return None


def _splits(splits) -> str | None:
    from importlib.resources import files

    if isinstance(splits, dict):  # a block set to null is left out (a config cannot delete a merged key)
        splits = {block: split for block, split in splits.items() if split is not None}
    if not isinstance(splits, dict) or not splits:
        return "eval.splits must map block names to scene splits, e.g. {seen: train, unseen: test}"
    scenes = files("mosab.conf") / "scenes"
    for split in splits.values():
        source = str(split).rpartition(":")[0]
        if source and not (scenes / f"{source}.yaml").is_file():
            known = sorted(p.name[:-5] for p in scenes.iterdir() if p.name.endswith(".yaml"))
            return (f"eval.splits: scene source {source!r} is not in conf/scenes/ (known: {', '.join(known)}); "
                    f"write <source>:<split>, e.g. igibson:train")
    return None


def eval_k(value) -> str | None:
    k, n = value("eval.k"), value("task.num_categories")
    if k is not None and not 1 <= k <= n:
        return f"eval.k must be in 1..{n} (null: spread over task.k_min..k_max), got {k}"
    return None


#: the checks over several keys, in order
RULES = (task_episodes, world_and_crops, model_parts, eval_k, what_runs)


def _base() -> dict:
    """The base config file as written (interpolations unresolved), without Hydra's node."""
    from importlib.resources import files

    from omegaconf import OmegaConf

    tree = OmegaConf.to_container(OmegaConf.load(files("mosab.conf") / "config.yaml"), resolve=False)
    return {k: v for k, v in tree.items() if k not in ("defaults", "hydra")}


def _walk_leaves(node: dict, path: str):
    """(dotted key, value) of every leaf and every section of the base config."""
    for key, value in node.items():
        sub = f"{path}.{key}" if path else key
        yield sub, value
        if isinstance(value, dict):
            yield from _walk_leaves(value, sub)


@contextlib.contextmanager
def trusted_targets():
    """Check every config Hydra composes in this block (the run's, and each sweep job's)."""
    from hydra._internal.config_loader_impl import ConfigLoaderImpl

    load = ConfigLoaderImpl.load_configuration

    def checked(self, *args, **kwargs):
        cfg = load(self, *args, **kwargs)
        check_config(cfg)
        return cfg

    ConfigLoaderImpl.load_configuration = checked
    try:
        yield
    finally:
        ConfigLoaderImpl.load_configuration = load


def one_line(err: BaseException) -> str:
    """Hydra's multi-line message on one line: 'x\\n\\nOptions in y:\\n\\ta\\n\\tb' -> 'x; Options in y: a, b'."""
    text = str(err).split("Config search path:")[0]
    cause = err.__cause__
    if cause is not None and str(cause) and str(cause) not in text:
        text += "\n" + str(cause)
    out, listing = "", False
    for line in text.splitlines():
        item = line.strip()
        if not item:
            continue
        listed = listing and line[:1].isspace()  # an indented line after 'Options...:'
        out += (", " if listed else " " if out.endswith(".") else "; " if out else "") + item
        listing = listed or item.endswith(":")
    return re.sub(r":[;,] ", ": ", out)
