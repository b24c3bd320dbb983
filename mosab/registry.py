"""One registry for every interchangeable component, keyed by kind.

Components register themselves by decorator and are chosen by name from the
config, never by import path: ``@register("encoder", "nature_cnn")`` then
``get("encoder", "nature_cnn")``.  Asking for an unknown name raises an error
that lists what is registered for that kind.
"""
from __future__ import annotations

import importlib
from dataclasses import dataclass
from typing import Any, Callable

from mosab.errors import MosabError

#: Kinds known to the framework.  A kind exists (possibly empty) so that
#: ``mosab list`` can show it and a typo in a kind is caught as well.
KINDS = ("scene_source", "encoder", "head", "curriculum", "grad_stop", "action", "agent")

#: Modules whose import registers the built-in components.  Imported lazily so
#: that ``import mosab.registry`` stays cheap and free of cycles.
_BUILTIN_MODULES = ("mosab.sim.sources", "mosab.agents.encoders", "mosab.agents.heads", "mosab.agents.actions",
                    "mosab.train.curriculum", "mosab.train.grad_stop", "mosab.agents.simple", "mosab.agents.sgolam")


class RegistryError(MosabError, KeyError):
    """An unknown kind or name; the message lists the valid choices."""

    def __str__(self) -> str:  # KeyError quotes its message; we want it plain
        return str(self.args[0])


@dataclass(frozen=True)
class Entry:
    kind: str
    name: str
    obj: Any

    @property
    def doc(self) -> str:
        """First line of the component's docstring."""
        text = (getattr(self.obj, "__doc__", None) or "").strip()
        return text.splitlines()[0] if text else ""


_REGISTRY: dict[str, dict[str, Entry]] = {kind: {} for kind in KINDS}
_loaded = False


def register(kind: str, name: str) -> Callable[[Any], Any]:
    """Class/function decorator: register ``obj`` as component ``name`` of ``kind``."""
    _check_kind(kind)

    def deco(obj: Any) -> Any:
        existing = _REGISTRY[kind].get(name)
        if existing is not None and existing.obj is not obj:
            raise ValueError(f"{kind} {name!r} is already registered by {existing.obj!r}")
        _REGISTRY[kind][name] = Entry(kind, name, obj)
        return obj

    return deco


def get(kind: str, name: str) -> Any:
    """The component registered as ``name`` of ``kind``."""
    _check_kind(kind)
    _load_builtins()
    try:
        return _REGISTRY[kind][name].obj
    except KeyError:
        known = ", ".join(sorted(_REGISTRY[kind])) or "(none)"
        raise RegistryError(f"unknown {kind} {name!r}; registered {kind}s: {known}") from None


def names(kind: str) -> list[str]:
    _check_kind(kind)
    _load_builtins()
    return sorted(_REGISTRY[kind])


def entries() -> dict[str, list[Entry]]:
    """Every kind with its entries, sorted by name (what ``mosab list`` prints)."""
    _load_builtins()
    return {kind: [_REGISTRY[kind][n] for n in sorted(_REGISTRY[kind])] for kind in KINDS}


def _check_kind(kind: str) -> None:
    if kind not in _REGISTRY:
        raise RegistryError(f"unknown component kind {kind!r}; kinds: {', '.join(KINDS)}")


def _load_builtins() -> None:
    global _loaded
    if not _loaded:
        _loaded = True
        for module in _BUILTIN_MODULES:
            importlib.import_module(module)
