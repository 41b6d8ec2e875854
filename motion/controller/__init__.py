"""Cartesian QP controllers behind one interface, chosen by name.

``make_controller("osqp" | "placo", model, cell, settings)`` builds one;
an unknown name raises :class:`plugins.errors.UnknownNameError`.
"""

from __future__ import annotations

from collections.abc import Callable

from motion.cell import Cell
from motion.controller.base import (
    CartesianController,
    ControllerSettings,
    StepInfo,
    down_rotation,
)
from motion.model import RobotModel
from plugins.errors import UnknownNameError

__all__ = [
    "BACKENDS",
    "CartesianController",
    "ControllerSettings",
    "StepInfo",
    "down_rotation",
    "make_controller",
]


def _osqp(
    model: RobotModel, cell: Cell, settings: ControllerSettings
) -> CartesianController:
    from motion.controller.osqp_backend import OsqpController

    return OsqpController(model, cell, settings)


def _placo(
    model: RobotModel, cell: Cell, settings: ControllerSettings
) -> CartesianController:
    from motion.controller.placo_backend import PlacoController

    return PlacoController(model, cell, settings)


#: Backend name -> factory(model, cell, settings).
BACKENDS: dict[
    str, Callable[[RobotModel, Cell, ControllerSettings], CartesianController]
] = {
    "osqp": _osqp,
    "placo": _placo,
}


def make_controller(
    name: str,
    model: RobotModel,
    cell: Cell | None = None,
    settings: ControllerSettings | None = None,
) -> CartesianController:
    """Build the controller backend ``name`` for ``model`` in ``cell``."""
    factory = BACKENDS.get(name)
    if factory is None:
        raise UnknownNameError("controller backend", name, BACKENDS)
    return factory(
        model,
        cell if cell is not None else model.cell,
        settings or ControllerSettings(),
    )
