"""The real cell's config file: one TOML of the tables a real run needs.

The cell config (TOML) holds every table the real cell needs, each optional
except a calibrated camera::

    [cell]        # motion.cell.Cell: table plane, workspace box, speed scaling
    [camera]      # perception CameraSettings: intrinsics and T_base_camera (bagbot calibrate)
    [driver]      # options of the arm driver (lbr-ros2: LbrRos2Settings fields)
    [gripper]     # options of the gripper (robotiq: RobotiqSettings fields)
    [gate]        # motion.gate.GateSettings: start_tolerance_rad
    [calibration] # written by bagbot calibrate, for the record

:func:`load_real_config` reads it into a :class:`RealCellConfig`; the real
world (:mod:`bagbot.real_world`), the arm and gripper factories
(:mod:`bagbot.real_driver`) and the ``dry-run``, ``execute`` and ``calibrate``
commands all read it through here.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from motion.cell import Cell, cell_from_dict, cell_source, cell_table
from motion.gate import GateSettings, gate_settings_from_dict
from perception.geometry import CameraSettings
from plugins.checks import read_document, shown
from plugins.errors import ConfigError, FileValueError, InvalidValueError


@dataclass(frozen=True)
class RealCellConfig:
    """The parsed cell config file (see the module docstring)."""

    cell: Cell = field(default_factory=Cell)
    camera: CameraSettings = field(default_factory=CameraSettings)
    driver: dict[str, Any] = field(default_factory=dict)
    gripper: dict[str, Any] = field(default_factory=dict)
    gate: GateSettings = field(default_factory=GateSettings)
    calibrated: bool = False
    source: str = "<defaults>"


def load_real_config(path: str | Path | None, flat_ok: bool = False) -> RealCellConfig:
    """Read the cell config; None gives the defaults (an uncalibrated camera).

    ``flat_ok`` also takes a file of cell keys only (as ``motion.cell.load_cell``
    does; ``bagbot dry-run``), which has no other table. Without it the file
    must be tables: calibrate writes [camera] and [cell] into it.
    """
    if path is None:
        return RealCellConfig()
    p = Path(path)
    data = read_document(p, "cell config (TOML)", "toml")
    cell_keys = cell_table(data, str(p), flat_ok=flat_ok)  # load_cell's rule
    source = cell_source(p, data)
    if cell_keys is data:  # a flat file: all of it is the cell
        data = {}
    camera_table = data.get("camera", {})
    try:
        cell = cell_from_dict(cell_keys, source=source)
    except FileValueError as exc:  # a range the Cell checks: a config error here
        raise ConfigError(
            exc.source,
            f"{shown(exc.value)} is invalid: expected {exc.expected}",
            exc.name,
        ) from None
    return RealCellConfig(
        cell=_checked_home(cell, source),
        camera=CameraSettings.from_dict(camera_table, source=f"{p} [camera]"),
        driver=dict(data.get("driver", {})),
        gripper=dict(data.get("gripper", {})),
        gate=gate_settings_from_dict(data.get("gate", {}), source=f"{p} [gate]"),
        calibrated="T_base_camera" in camera_table,
        source=str(p),
    )


def _checked_home(cell: Cell, source: str) -> Cell:
    """``cell``, its ``home_q_rad`` checked on the arm's model now: a refusal names the file."""
    if cell.home_q_rad is None:
        return cell
    from motion.model import RobotModel

    try:
        RobotModel.load(cell)
    except InvalidValueError as exc:
        raise ConfigError(source, exc.expected, "home_q_rad") from None
    return cell


def run_cell(config: Any, run_dir: str | Path = "") -> Cell:
    """The cell a run planned on, read back from its config (``bagbot view``).

    A real run (``world = "real"``) planned on the ``[cell]`` of the cell
    config its ``[real] cell_config`` names (kept absolute when the run
    started; a relative one, of an older run, is read from the current folder,
    as ``evaluate`` and ``--resume`` read it); a physics run
    (``world = "mujoco"``) on that of its ``[physics] cell_config``; every
    other world plans on the default cell. A cell config that is gone or broken is
    a ConfigError that names the file and the run whose config names it.
    """
    from plugins.errors import BagbotError, ConfigError

    real = getattr(config, "real", None)
    path = getattr(real, "cell_config", "") if config.world == "real" else ""
    key = "real.cell_config"
    if config.world == "mujoco":  # the physics world's own cell config
        path = getattr(getattr(config, "physics", None), "cell_config", "")
        key = "physics.cell_config"
    if not path:
        return Cell()
    try:
        return load_real_config(path, flat_ok=True).cell
    except BagbotError as exc:
        source = str(Path(run_dir) / "config.toml") if run_dir else "the run's config"
        raise ConfigError(
            source,
            f"the cell config the run planned on ({path}): {exc}",
            key,
        ) from None
