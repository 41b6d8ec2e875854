"""Compose the plugin manager: the wings' built-in plugins, then third parties.

This is the one place that knows every wing's built-in plugin module; the
wings themselves never import each other (see the import-linter contracts).
"""

from __future__ import annotations

from functools import lru_cache

import bagbot.plugin
import bagbot.real_plugin
import learners.plugin
import motion.drivers.plugin
import motion.plugin
import perception.plugin
from plugins.manager import PluginSet, load_plugins

BUILTIN_PLUGINS: tuple[tuple[str, object], ...] = (
    ("bagbot.learners", learners.plugin),
    ("bagbot.perception", perception.plugin),
    ("bagbot.motion", motion.plugin),
    ("bagbot.app", bagbot.plugin),
    ("bagbot.real", bagbot.real_plugin),
    ("bagbot.motion.drivers", motion.drivers.plugin),
)


def load(autoload: bool | None = None) -> PluginSet:
    """A fresh plugin set: built-ins plus (unless switched off) entry points."""
    return load_plugins(BUILTIN_PLUGINS, autoload=autoload)


@lru_cache(maxsize=1)
def default_plugins() -> PluginSet:
    """The process-wide plugin set, loaded once on first use."""
    return load()
