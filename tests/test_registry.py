"""The component registry: registration, lookup and its errors."""
import pytest

from mosab import registry
from mosab.errors import MosabError


def test_builtin_scene_sources_are_registered():
    assert {"procedural", "igibson"} <= set(registry.names("scene_source"))
    assert registry.get("scene_source", "procedural").__name__ == "ProceduralSource"


def test_unknown_name_lists_the_registered_ones():
    with pytest.raises(registry.RegistryError) as err:
        registry.get("scene_source", "matterport")
    msg = str(err.value)
    assert "unknown scene_source 'matterport'" in msg and "igibson" in msg and "procedural" in msg
    assert isinstance(err.value, MosabError)


def test_unknown_kind_lists_the_kinds():
    with pytest.raises(registry.RegistryError, match="kinds: scene_source, encoder"):
        registry.register("encoders", "x")


def test_register_and_docs(monkeypatch):
    monkeypatch.setitem(registry._REGISTRY, "agent", dict(registry._REGISTRY["agent"]))

    @registry.register("agent", "test_dummy")
    class Dummy:
        """A dummy agent for this test.

        More text that `mosab list` does not show."""

    assert registry.get("agent", "test_dummy") is Dummy
    entry = next(e for e in registry.entries()["agent"] if e.name == "test_dummy")
    assert entry.doc == "A dummy agent for this test."
    registry.register("agent", "test_dummy")(Dummy)  # re-registering the same object is fine
    with pytest.raises(ValueError, match="already registered"):
        registry.register("agent", "test_dummy")(object)
