"""Guards of the composed config: what it may make Hydra run, the types and
ranges of its values, and Hydra's errors as one line.

mosab never instantiates objects from configs (components are chosen by
registered name), but Hydra does: it instantiates ``hydra.callbacks.*`` by their
``_target_`` and hands ``hydra.job_logging``/``hydra_logging`` to
``logging.config.dictConfig``, which calls the ``class``/``()`` it names.  So a
YAML file or an override could run ``os.system``.  :func:`trusted_targets` checks
every composed config before Hydra uses it: callbacks must be Hydra
``Callback`` classes from mosab or Hydra, logging may only name ``logging.*``
classes, launchers and sweepers must come from Hydra's plugins, and
``_target_`` appears nowhere else.

:func:`check_types` compares a job's config with the base ``conf/config.yaml``:
a number, flag or section replaced by a value of another kind is an error that
names the key, as is a ``train`` value out of its range (the world, task and obs
sections check their own ranges).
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
#: ranges of values the trainer would use before it could check them
RANGES = {"train.total_steps": ">= 1", "train.rollout_steps": ">= 1", "train.minibatch": ">= 2",
          "train.epochs": ">= 1", "train.lr": "> 0", "train.adam_eps": "> 0", "train.clip": "> 0",
          "train.max_grad_norm": "> 0", "train.gamma": "0..1", "train.gae_lambda": "0..1", "train.threads": ">= 1",
          "train.eval_every": ">= 0", "train.checkpoint_every": ">= 1", "train.keep_checkpoints": ">= 0"}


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
    """Refuse values whose kind differs from the base config's, and train values out of range."""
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
    for key, spec in RANGES.items():
        value = OmegaConf.select(cfg, key, default=None)
        if value is not None and not _in_range(float(value), spec):
            raise ConfigError(f"{key} must be {spec}, got {value!r}")


def _in_range(value: float, spec: str) -> bool:
    if ".." in spec:
        lo, hi = (float(v) for v in spec.split(".."))
        return lo <= value <= hi
    op, bound = spec.split()
    return value >= float(bound) if op == ">=" else value > float(bound)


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
