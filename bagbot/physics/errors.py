"""The physics world's errors: no mujoco package, or no GL backend that renders offscreen.

They import nothing of mujoco, so the factory and the CLI can raise and name
them on a machine without the ``[physics]`` extra.
"""

from __future__ import annotations

from plugins.errors import PluginError


class PhysicsUnavailableError(PluginError):
    """The ``mujoco`` package (the ``[physics]`` extra) is not installed."""

    def __init__(self) -> None:
        self.package = "mujoco"
        super().__init__(
            "world mujoco",
            "needs the mujoco package, not installed: pip install -e '.[physics]'",
        )


class RenderUnavailableError(PluginError):
    """The physics world's camera cannot render offscreen with this ``MUJOCO_GL``."""

    def __init__(self, backend: str, reason: str) -> None:
        self.backend = backend
        self.reason = reason
        super().__init__(
            "world mujoco",
            f"its camera cannot render with MUJOCO_GL={backend!r} ({reason}); expected "
            "'egl' (Debian's libegl1) or 'osmesa' (libosmesa6) on a headless machine",
        )
