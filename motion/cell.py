"""The robot cell: table plane, workspace box, margins, TCP offset, speed scaling.

All lengths are metres in the robot's base frame (z up, the base standing on
the table surface, so the default table plane is z = 0). The defaults live in
the :class:`Cell` dataclass and nowhere else; a TOML file overrides any subset
of them, either at the top level (a file of cell keys only) or under a
``[cell]`` table (a cell-config file, see :data:`CONFIG_TABLES`)::

    [cell]
    table_z_m = 0.0
    workspace_min_m = [0.25, -0.45, 0.0]
    joint_velocity_scale = 0.3
    gripper = "2f85"        # a name of motion/data/grippers.toml (default "3f")
    home_q_rad = [-0.7, 0.5, 0.0, -1.05, 0.0, 1.6, 0.0]   # where the arm waits

A file with any table is a cell-config file: only its ``[cell]`` table is
the cell (:func:`cell_table` decides this for every reader of the file).

The gripper names the collision geometry (``motion.grippers``); its published
flange-to-fingertip length is the default TCP offset.
"""

from __future__ import annotations

import logging
import math
import numbers
from dataclasses import asdict, dataclass, fields, replace
from pathlib import Path
from typing import Any

from motion.grippers import DEFAULT_GRIPPER, gripper_geometry, gripper_names
from plugins.checks import expect_number, read_document, renamed_keys, shown
from plugins.errors import ConfigError, FileValueError, InvalidValueError

log = logging.getLogger(__name__)

_VECTOR_KEYS = ("workspace_min_m", "workspace_max_m")
_TEXT_KEYS = ("gripper",)
#: Keys holding one joint position per joint (7 values, radians), or nothing.
_JOINT_KEYS = ("home_q_rad",)
#: A joint position farther than this from zero is no iiwa's, rad.
MAX_JOINT_RAD = 2 * math.pi
#: The tables of a cell-config file (docs/running-on-the-robot.md); the real world reads them all.
CONFIG_TABLES = ("calibration", "camera", "cell", "driver", "gate", "gripper")
#: No coordinate of the cell lies farther than this from the base (reach: 0.82 m).
MAX_CELL_M = 3.0


@dataclass(frozen=True)
class Cell:
    """Geometry and limits of the work cell.

    Attributes:
        table_z_m: Height of the table plane in the base frame, metres.
        workspace_min_m: Lower corner (x, y, z) of the box the TCP may visit, metres.
        workspace_max_m: Upper corner (x, y, z) of that box, metres.
        table_margin_m: Clearance every arm and gripper sphere keeps above the
            table, metres.
        contact_margin_m: Clearance the fingertip spheres keep above the table
            during the contact phase of GRASP / SCRATCH / CLOSE, metres.
        guard_band_rad: Distance kept from every joint position limit, radians.
        joint_velocity_scale: Fraction of the joint velocity limits the plans
            are timed to (TOPP-RA) and checked against, in [0.01, 1]
            (:data:`MIN_SCALE`). The TOML
            key was ``speed_scale`` before; that key is still read, with a
            deprecation warning (:data:`RENAMED_KEYS`).
        accel_scale: Fraction of the joint acceleration limits used, in
            [0.01, 1] (:data:`MIN_SCALE`; the velocity scale's range too).
        tcp_offset_m: Distance from the flange to the TCP along the flange z
            axis, metres. Unset (None): the gripper's fingertip centre
            (``GripperGeometry.tcp_offset_m``) plus ``gripper_mount_m``; the
            field then holds that resolved value.
        driver_rate_hz: Rate at which trajectories are sampled and commanded, Hz.
        gripper: Name of the gripper's collision geometry (``motion.grippers``:
            "3f" the Robotiq 3-Finger, "2f85" the Robotiq 2F-85).
        gripper_mount_m: Thickness of the adapter between the flange and the
            gripper's mounting face, metres; moves the gripper and its TCP out.
        table_tolerance_m: A real run refuses to start when the table measured
            by the camera (at the workspace box's centre) is further than this
            from ``table_z_m``, metres.
        table_tilt_tolerance_deg: ... or when the measured table is tilted more
            than this, degrees (0.3: a tilt that alone moves the plane by under
            3 mm at the default box's farthest corner, 0.54 m from its centre).
        home_q_rad: The waiting pose every plan starts and ends at, (7,) joint
            positions in radians; None: the arm's data home
            (``motion/data/iiwa14_limits.toml``). Where the arm waits is the
            cell's choice: clear of the table, the bag and the camera's view.
            ``RobotModel.load`` (and ``bagbot.cell_config``) checks it against the
            joint limits (minus the guard band), the workspace box (its TCP
            inside) and the table (every sphere above its margin).
    """

    table_z_m: float = 0.0
    workspace_min_m: tuple[float, float, float] = (0.25, -0.45, 0.0)
    workspace_max_m: tuple[float, float, float] = (0.85, 0.45, 0.8)
    table_margin_m: float = 0.03
    contact_margin_m: float = 0.005
    guard_band_rad: float = 0.05
    joint_velocity_scale: float = 0.5
    accel_scale: float = 0.5
    tcp_offset_m: float | None = None
    driver_rate_hz: float = 100.0
    gripper: str = DEFAULT_GRIPPER
    gripper_mount_m: float = 0.0
    table_tolerance_m: float = 0.003
    table_tilt_tolerance_deg: float = 0.3
    home_q_rad: tuple[float, ...] | None = None

    def __post_init__(self) -> None:
        if not isinstance(self.gripper, str):
            raise InvalidValueError("gripper", self.gripper, "a gripper name")
        geometry = gripper_geometry(self.gripper)  # UnknownNameError lists the choices
        # remembered (not a field) so with_overrides can re-derive it for a new gripper
        object.__setattr__(self, "_tcp_from_gripper", self.tcp_offset_m is None)
        if self.tcp_offset_m is None:
            mount = self.gripper_mount_m
            if isinstance(mount, bool) or not isinstance(mount, int | float):
                raise InvalidValueError("gripper_mount_m", mount, "a number")
            if not math.isfinite(mount):
                raise InvalidValueError("gripper_mount_m", mount, "a finite number")
            object.__setattr__(
                self, "tcp_offset_m", geometry.tcp_offset_m + float(mount)
            )
        for f in fields(self):
            value = getattr(self, f.name)
            if f.name in _TEXT_KEYS:
                continue
            if f.name in _JOINT_KEYS:
                if value is not None:
                    object.__setattr__(self, f.name, _joint_vector(f.name, value))
                continue
            if f.name in _VECTOR_KEYS:
                if len(value) != 3:
                    raise InvalidValueError(
                        f.name, value, "three finite numbers (x, y, z) in metres"
                    )
                for v in value:
                    expect_number(f.name, v, -MAX_CELL_M, MAX_CELL_M, what="metres")
                object.__setattr__(self, f.name, tuple(float(v) for v in value))
            else:
                expect_number(f.name, value, -1e6, 1e6)
                object.__setattr__(self, f.name, float(value))
        expect_number(
            "table_z_m", self.table_z_m, -MAX_CELL_M, MAX_CELL_M, what="metres"
        )
        expect_number("table_margin_m", self.table_margin_m, 0.0, 0.5, what="metres")
        lo, hi = self.workspace_min_m, self.workspace_max_m
        for axis, a, b in zip("xyz", lo, hi, strict=True):
            if not a < b:
                raise InvalidValueError(
                    "workspace_max_m", hi, f"{axis} above workspace_min_m's {axis}={a}"
                )
        if lo[2] < self.table_z_m:
            raise InvalidValueError(
                "workspace_min_m",
                lo,
                f"z >= table_z_m={self.table_z_m} (nothing below the table)",
            )
        _positive_fraction("joint_velocity_scale", self.joint_velocity_scale)
        _positive_fraction("accel_scale", self.accel_scale)
        for key in ("table_margin_m", "contact_margin_m", "guard_band_rad"):
            if getattr(self, key) < 0.0:
                raise InvalidValueError(key, getattr(self, key), ">= 0")
        if self.contact_margin_m > self.table_margin_m:
            raise InvalidValueError(
                "contact_margin_m",
                self.contact_margin_m,
                f"<= table_margin_m={self.table_margin_m}",
            )
        if self.guard_band_rad > 0.5:
            raise InvalidValueError("guard_band_rad", self.guard_band_rad, "<= 0.5 rad")
        if not 0.0 <= self.gripper_mount_m <= 0.1:
            raise InvalidValueError(
                "gripper_mount_m", self.gripper_mount_m, "0 .. 0.1 m of adapter"
            )
        if not 0.0 <= self.tcp_offset_m <= 0.4:  # type: ignore[operator]
            raise InvalidValueError(
                "tcp_offset_m", self.tcp_offset_m, "0 .. 0.4 m past the flange"
            )
        if not 1.0 <= self.driver_rate_hz <= 1000.0:
            raise InvalidValueError(
                "driver_rate_hz", self.driver_rate_hz, "1 .. 1000 Hz"
            )

        if not 0.0 < self.table_tolerance_m <= 0.05:
            raise InvalidValueError(
                "table_tolerance_m", self.table_tolerance_m, "0 < metres <= 0.05"
            )
        if not 0.0 < self.table_tilt_tolerance_deg <= 10.0:
            raise InvalidValueError(
                "table_tilt_tolerance_deg",
                self.table_tilt_tolerance_deg,
                "0 < degrees <= 10",
            )

    def with_overrides(self, **changes: Any) -> Cell:
        """A copy with some fields changed (validated like any other cell).

        A TCP offset that came from the gripper follows a changed gripper or mount.
        """
        # left unset, so it stays derived through any chain of overrides
        if getattr(self, "_tcp_from_gripper", False) and "tcp_offset_m" not in changes:
            changes["tcp_offset_m"] = None
        return replace(self, **changes)

    def in_workspace(self, point_m: Any, tol_m: float = 0.0) -> bool:
        """True when (x, y, z) in metres lies inside the workspace box (+ ``tol_m``)."""
        p = [float(v) for v in point_m]
        return all(
            a - tol_m <= v <= b + tol_m
            for v, a, b in zip(
                p, self.workspace_min_m, self.workspace_max_m, strict=True
            )
        )

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready fields (vectors as lists)."""
        d = asdict(self)
        for key in _VECTOR_KEYS:
            d[key] = list(d[key])
        for key in _JOINT_KEYS:
            if d[key] is not None:
                d[key] = list(d[key])
        return d


def _joint_vector(key: str, value: Any) -> tuple[float, ...]:
    """``value`` as 7 finite joint positions (rad), else InvalidValueError naming ``key``."""
    expected = "7 finite joint positions in radians (A1..A7)"
    if isinstance(value, str | bytes) or not hasattr(value, "__len__"):
        raise InvalidValueError(key, value, expected)
    if len(value) != 7:
        raise InvalidValueError(key, value, f"{expected}, got {len(value)}")
    for i, v in enumerate(value):
        joint = f"A{i + 1}"
        if isinstance(v, bool) or not isinstance(v, numbers.Real):
            raise InvalidValueError(key, value, f"{expected}; {joint} is {v!r}")
        if not math.isfinite(v):
            raise InvalidValueError(key, value, f"{expected}; {joint} is {v}")
        if abs(v) > MAX_JOINT_RAD:
            raise InvalidValueError(
                key, value, f"{expected}, each within +-2 pi; {joint} is {v}"
            )
    return tuple(float(v) for v in value)


#: The smallest speed or acceleration scale: a plan's duration grows as one
#: over it, and its checks and samples with that (at 0.001 a GRASP+LIFT lasted
#: 26 min and took 2 GB to plan).
MIN_SCALE = 0.01


def _positive_fraction(key: str, value: float) -> None:
    if not MIN_SCALE <= value <= 1.0:
        raise InvalidValueError(key, value, f"a fraction in [{MIN_SCALE}, 1]")


#: The cell's own keys ("gripper" is a key and a table's name: a flat file's
#: gripper = "2f85" is the cell's).
_CELL_FIELDS = frozenset(f.name for f in fields(Cell))


def cell_table(
    data: dict[str, Any], source: str = "<dict>", flat_ok: bool = True
) -> dict[str, Any]:
    """The cell's keys of a parsed cell file: the whole file, or its ``[cell]`` table.

    A file with no table holds cell keys at the top level (when ``flat_ok``;
    the real world, which reads and writes the other tables too, asks for
    tables). A file with any table is a cell-config file: its top level holds
    only the tables of :data:`CONFIG_TABLES` (``[gate]`` alone leaves the
    cell at its defaults), so a table's name is never taken for a cell key.

    Raises:
        ConfigError: A file of tables (or any file, without ``flat_ok``) has
            an unknown table or a key outside the tables (the key is named).
    """
    if flat_ok and not any(isinstance(v, dict) for v in data.values()):
        for key in CONFIG_TABLES:
            if key in data and key not in _CELL_FIELDS:  # "cell = 5": a table's name
                raise ConfigError(
                    source,
                    f"expected a table [{key}], got {shown(data[key])}",
                    key,
                )
        return data
    for key, value in data.items():
        if not isinstance(value, dict):
            raise ConfigError(
                source,
                f"a key outside the tables of a cell-config file (cell keys go "
                f"under [cell]; tables: {', '.join(CONFIG_TABLES)})",
                key,
            )
        if key not in CONFIG_TABLES:
            raise ConfigError(
                source, f"unknown table (known: {', '.join(CONFIG_TABLES)})", key
            )
    return data.get("cell", {})


#: Cell keys renamed: old TOML key -> new one. The old key is read with a
#: deprecation warning; both in one table is refused.
RENAMED_KEYS: dict[str, str] = {"speed_scale": "joint_velocity_scale"}


def _float(source: str, key: str, value: int | float) -> float:
    """``value`` as a float; an integer too large for one (a 400-digit TOML int) is a ConfigError."""
    try:
        return float(value)
    except OverflowError:
        digits = len(str(abs(int(value))))
        raise ConfigError(
            source, f"an integer of {digits} digits is too large for a number", key
        ) from None


def cell_from_dict(data: dict[str, Any], source: str = "<dict>") -> Cell:
    """Build a :class:`Cell` from a mapping of cell keys (unknown keys are errors)."""
    known = {f.name for f in fields(Cell)}
    kwargs: dict[str, Any] = {}
    data = renamed_keys(data, RENAMED_KEYS, source)
    for key, value in data.items():
        if key not in known:
            raise ConfigError(
                source, f"unknown key (known: {', '.join(sorted(known))})", key
            )
        if key in _TEXT_KEYS:
            if not isinstance(value, str):
                raise ConfigError(source, f"expected a name, got {value!r}", key)
            if value not in gripper_names():
                known = ", ".join(gripper_names())
                raise ConfigError(
                    source, f"unknown gripper {value!r} (known: {known})", key
                )
            kwargs[key] = value
        elif key in _VECTOR_KEYS:
            if not isinstance(value, list | tuple) or len(value) != 3:
                raise ConfigError(
                    source, f"expected a list of 3 numbers, got {value!r}", key
                )
            if not all(
                isinstance(v, int | float) and not isinstance(v, bool) for v in value
            ):
                raise ConfigError(source, f"expected numbers, got {value!r}", key)
            kwargs[key] = tuple(_float(source, key, v) for v in value)
        elif key in _JOINT_KEYS:
            if value is None:  # to_dict's unset
                continue
            if not isinstance(value, list | tuple) or len(value) != 7:
                raise ConfigError(
                    source,
                    f"expected a list of 7 joint positions (rad), got {value!r}",
                    key,
                )
            if not all(
                isinstance(v, int | float) and not isinstance(v, bool) for v in value
            ):
                raise ConfigError(source, f"expected numbers, got {value!r}", key)
            kwargs[key] = tuple(_float(source, key, v) for v in value)
        else:
            if isinstance(value, bool) or not isinstance(value, int | float):
                raise ConfigError(source, f"expected a number, got {value!r}", key)
            kwargs[key] = _float(source, key, value)
    try:
        return Cell(**kwargs)
    except InvalidValueError as exc:  # a range the Cell checks: name the file too
        if source == "<dict>":
            raise
        raise FileValueError(
            source, exc.name, exc.value, exc.expected, shown(exc.value)
        ) from None


def cell_source(path: str | Path, data: dict[str, Any]) -> str:
    """How messages name the cell keys of the parsed file ``data`` at ``path``.

    "c.toml [cell]" for a file of tables, "c.toml" for a flat file of cell keys.
    """
    tables = any(isinstance(v, dict) for v in data.values())
    return f"{path} [cell]" if tables else str(path)


def load_cell(path: str | Path | None = None) -> Cell:
    """Load the cell from a TOML file; ``None`` gives the defaults.

    Raises:
        ConfigError: The file is missing, is not TOML, or has an unknown or
            mistyped key (the key is named).
        FileValueError: A value is out of range (an InvalidValueError that
            names the file and the key).
    """
    if path is None:
        return Cell()
    p = Path(path)
    data = read_document(p, "cell config (TOML)", "toml")
    cell = cell_from_dict(cell_table(data, str(p)), source=cell_source(p, data))
    log.debug("loaded cell from %s: %s", p, cell)
    return cell
