"""Built-in plugin of the learners wing: registers what the wing provides."""

from __future__ import annotations

from plugins.hookspecs import hookimpl  # noqa: F401  (hook implementations go here)
