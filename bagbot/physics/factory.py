"""The ``mujoco`` world factory: checks the extra is installed, reads the run config.

The physics world takes from the run config the bag (``sim.bag``), the table
centre and the position range of the bag (``sim.table_center_m``,
``sim.position_range_m``) and its physics parameters from the ``[physics]``
section (:class:`bagbot.physics.settings.PhysicsSettings`), whose
``cell_config`` names the cell (gripper, table, margins) to build and plan on.
"""

from __future__ import annotations

import importlib.util
from typing import TYPE_CHECKING, Any

from bagbot.physics.errors import PhysicsUnavailableError, RenderUnavailableError

if TYPE_CHECKING:
    from motion.cell import Cell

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


def physics_cell(settings: Any) -> Cell | None:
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


def check_physics_config(config: Any) -> None:
    """Everything the ``mujoco`` world would refuse, without building it (no physics, no GL context).

    The extra, the ``MUJOCO_GL`` value, ``[physics] cell_config``, the time
    step against the cell's driver rate and the bag's size against
    ``sim.bag``'s profile. ``bagbot experiment`` calls it for
    every bag before its first row; the world itself checks the same.
    """
    if importlib.util.find_spec("mujoco") is None:
        raise PhysicsUnavailableError()
    from bagbot.physics import ensure_gl_backend
    from bagbot.physics.bag_size import sized_for_bag
    from bagbot.physics.settings import PhysicsSettings, check_driver_period
    from motion.cell import Cell
    from perception.profiles import load_profile

    ensure_gl_backend()
    settings = getattr(config, "physics", None) or PhysicsSettings()
    cell = physics_cell(settings) or Cell()
    check_driver_period(settings, cell.driver_rate_hz)
    sim = getattr(config, "sim", None)
    if sim is not None:
        sized_for_bag(settings, load_profile(sim.bag))
