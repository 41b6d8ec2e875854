"""Built-in plugin of the application: registers worlds."""

from __future__ import annotations

from plugins.hookspecs import hookimpl  # noqa: F401  (hook implementations go here)
