"""The ``mujoco`` world factory: checks the extra is installed, reads the run config.

The physics world takes from the run config the bag (``sim.bag``), the table
centre and the position range of the bag (``sim.table_center_m``,
``sim.position_range_m``) and its physics parameters from the ``[physics]``
section (:class:`bagbot.physics.settings.PhysicsSettings`).
"""

from __future__ import annotations

import importlib.util
from typing import Any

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


def make_physics_world(config: Any = None, seed: int = 0) -> Any:
    """A :class:`bagbot.physics.world.PhysicsWorld` for ``config`` (defaults without one)."""
    if importlib.util.find_spec("mujoco") is None:
        raise PhysicsUnavailableError()
    from bagbot.physics.world import PhysicsWorld

    sim = getattr(config, "sim", None)
    if sim is None:
        return PhysicsWorld(seed=seed)
    return PhysicsWorld(
        settings=getattr(config, "physics", None),
        seed=seed,
        bag=sim.bag,
        table_center_m=tuple(sim.table_center_m),
        position_range_m=sim.position_range_m,
    )
