"""Registries, the plugin manager, built-ins and the autoload switch."""

import pytest

from plugins import (
    DuplicateNameError,
    PluginError,
    Registry,
    UnknownNameError,
    hookimpl,
    load_plugins,
)
from plugins.manager import autoload_enabled


def test_unknown_name_lists_known():
    """An unknown name's error lists the registered names."""
    reg = Registry("learner")
    reg.add("b", object, provider="x")
    reg.add("a", object, provider="x")
    with pytest.raises(UnknownNameError) as info:
        reg.get("zzz")
    assert info.value.known == ("a", "b")
    assert "known learners: a, b" in str(info.value)


def test_duplicate_name_rejected():
    """A name can be registered once; the error names both providers."""
    reg = Registry("camera")
    reg.add("files", object, provider="one")
    with pytest.raises(DuplicateNameError) as info:
        reg.add("files", object, provider="two")
    assert (info.value.first, info.value.second) == ("one", "two")


class _Plugin:
    @hookimpl
    def register_learners(self, register):
        register("toy", dict, description="a toy")


def test_load_plugins_fills_registries_with_provider():
    """Hooks fill registries; built-ins are attributed to bagbot."""
    plugins = load_plugins([("toy-plugin", _Plugin())], autoload=False)
    entry = plugins.learners.entry("toy")
    assert entry.provider == "bagbot"
    assert entry.description == "a toy"
    assert plugins.learners.create("toy", a=1) == {"a": 1}


class _Broken:
    @hookimpl
    def register_learners(self, register):
        raise RuntimeError("boom")


def test_broken_plugin_is_reported():
    """A hook that raises becomes a PluginError naming the plugin."""
    with pytest.raises(PluginError) as info:
        load_plugins([("broken", _Broken())], autoload=False)
    assert info.value.plugin == "broken"


@pytest.mark.parametrize(
    ("value", "expected"), [("1", False), ("yes", False), ("", True), ("0", True)]
)
def test_autoload_switch(monkeypatch, value, expected):
    """BAGBOT_DISABLE_PLUGIN_AUTOLOAD turns entry-point autoload off."""
    monkeypatch.setenv("BAGBOT_DISABLE_PLUGIN_AUTOLOAD", value)
    assert autoload_enabled() is expected


def test_a_factory_missing_a_required_option_is_named_not_a_type_error():
    """create() without an option the factory needs: PluginError naming it and what was given."""

    class FileCamera:
        def __init__(self, color: str, depth: str = "") -> None:
            self.color = color

    reg = Registry("camera")
    reg.add("files", FileCamera, provider="built-in")
    with pytest.raises(PluginError) as info:
        reg.create("files", depth="d.png")
    assert "camera 'files' needs the option(s) color; given: depth" in str(info.value)
    assert "__init__" not in str(info.value)
    assert reg.create("files", color="c.png").color == "c.png"


def test_a_lazy_factory_imports_its_target_only_when_used():
    """LazyFactory: a module that does not exist fails on the call, not on registration."""
    from plugins.lazy import LazyFactory

    reg = Registry("world")
    reg.add("ghost", LazyFactory("no_such_module_here", "make"), provider="p")
    assert "ghost" in reg
    with pytest.raises(ModuleNotFoundError):
        reg.create("ghost")
    made = LazyFactory("fractions", "Fraction")(numerator=3, denominator=6)
    assert str(made) == "1/2"
