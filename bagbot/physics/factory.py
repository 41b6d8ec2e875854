"""The ``mujoco`` world factory: checks the extra is installed, reads the run config.

The physics world takes from the run config the bag (``sim.bag``), the table
centre and the position range of the bag (``sim.table_center_m``,
``sim.position_range_m``) and its physics parameters from the ``[physics]``
section (:class:`bagbot.physics.settings.PhysicsSettings`), whose
``cell_config`` names the cell (gripper, table, margins) to build and plan on.
"""

from __future__ import annotations

import importlib.util
from typing import Any

from bagbot.physics.errors import PhysicsUnavailableError, RenderUnavailableError

__all__ = ["PhysicsUnavailableError", "RenderUnavailableError", "make_physics_world"]


def make_physics_world(config: Any = None, seed: int = 0) -> Any:
    """A :class:`bagbot.physics.world.PhysicsWorld` for ``config`` (defaults without one)."""
    if importlib.util.find_spec("mujoco") is None:
        raise PhysicsUnavailableError()
    from bagbot.physics.world import PhysicsWorld

    sim = getattr(config, "sim", None)
    if sim is None:
        return PhysicsWorld(seed=seed)
    settings = getattr(config, "physics", None)
    return PhysicsWorld(
        settings=settings,
        seed=seed,
        bag=sim.bag,
        cell=physics_cell(settings),
        table_center_m=tuple(sim.table_center_m),
        position_range_m=sim.position_range_m,
    )


def physics_cell(settings: Any) -> Any:
    """The cell of ``[physics] cell_config`` (None: the default cell); its file's errors name the key."""
    path = getattr(settings, "cell_config", "")
    if not path:
        return None
    from bagbot.cell_config import load_real_config
    from plugins.errors import BagbotError, ConfigError

    try:
        return load_real_config(path, flat_ok=True).cell
    except BagbotError as exc:
        # the file's own error names the file: "<file> [cell]: gripper: ..."
        reason = str(exc).removeprefix("bad configuration in ")
        raise ConfigError("[physics]", reason, "physics.cell_config") from None
