"""The registry of gripper geometries: collision spheres and the default TCP of each.

``motion/data/grippers.toml`` is the one source: per gripper a title, the default
TCP offset (``tcp_offset_m``, flange-to-fingertip-centre length) and the collision
spheres, given in the gripper's mounting frame (z along the tool axis, metres).
The cell names the gripper in use (``[cell] gripper``); the robot model, the
controller's table rows and the independent plan check all take its spheres from
:func:`gripper_spheres`, attached to the flange link and shifted by the cell's
``gripper_mount_m`` (an adapter plate between flange and gripper).

Sources of every number: the comments of the TOML file and docs/motion.md.
"""

from __future__ import annotations

import importlib.resources
import math
import tomllib
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path
from typing import Any

from plugins.checks import toml_loads
from plugins.errors import ConfigError, UnknownNameError

#: The gripper the cell carries unless it says otherwise (the paper's and the authors').
DEFAULT_GRIPPER = "3f"
#: Link the gripper spheres are attached to: the flange (URDF link ``gripper``).
FLANGE_LINK = "gripper"
#: Spheres whose name starts with this are the fingertip spheres.
FINGERTIP_PREFIX = "fingertip"


@dataclass(frozen=True)
class SphereSpec:
    """One collision sphere: attached to ``link`` at ``offset_m`` (link frame), metres.

    Spheres on the ``tcp`` link are given in the TCP frame, so they follow a
    changed TCP offset; gripper spheres sit on the flange link.
    """

    name: str
    link: str
    offset_m: tuple[float, float, float]
    radius_m: float
    is_finger: bool


@dataclass(frozen=True)
class GripperGeometry:
    """One gripper's collision model.

    Attributes:
        name: Registry name (the ``[cell] gripper`` value), e.g. "3f".
        title: The product's name.
        tcp_offset_m: Default TCP distance past the mounting face along the tool
            axis, metres (the depth of the fingertip sphere centres).
        spheres: Collision spheres in the mounting frame (link ``gripper``).
    """

    name: str
    title: str
    tcp_offset_m: float
    spheres: tuple[SphereSpec, ...]

    @property
    def length_m(self) -> float:
        """Mounting face to the lowest point of any sphere along the tool axis, metres."""
        return max(s.offset_m[2] + s.radius_m for s in self.spheres)


def _data_path() -> Path:
    return Path(str(importlib.resources.files("motion") / "data" / "grippers.toml"))


def _number(source: str, key: str, value: Any, positive: bool = False) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise ConfigError(source, f"expected a number, got {value!r}", key)
    v = float(value)
    if not math.isfinite(v) or (positive and v <= 0.0):
        raise ConfigError(
            source, f"expected a {'positive' if positive else 'finite'} number", key
        )
    return v


def _parse(name: str, table: Any, source: str) -> GripperGeometry:
    """One ``[name]`` table of the gripper file, validated."""
    if not isinstance(table, dict):
        raise ConfigError(source, "expected a table", name)
    unknown = set(table) - {"title", "tcp_offset_m", "spheres"}
    if unknown:
        raise ConfigError(source, f"unknown keys {sorted(unknown)}", name)
    tcp = _number(source, f"{name}.tcp_offset_m", table.get("tcp_offset_m"), True)
    raw = table.get("spheres")
    if not isinstance(raw, list) or not raw:
        raise ConfigError(source, "expected a non-empty list of spheres", name)
    spheres: list[SphereSpec] = []
    for k, s in enumerate(raw):
        key = f"{name}.spheres[{k}]"
        if not isinstance(s, dict) or set(s) != {"name", "xyz_m", "radius_m"}:
            raise ConfigError(source, "expected {name, xyz_m, radius_m}", key)
        xyz = s["xyz_m"]
        if not isinstance(xyz, list) or len(xyz) != 3:
            raise ConfigError(source, f"xyz_m: expected 3 numbers, got {xyz!r}", key)
        spheres.append(
            SphereSpec(
                name=str(s["name"]),
                link=FLANGE_LINK,
                offset_m=tuple(_number(source, key, v) for v in xyz),  # type: ignore[arg-type]
                radius_m=_number(source, key, s["radius_m"], True),
                is_finger=str(s["name"]).startswith(FINGERTIP_PREFIX),
            )
        )
    names = [s.name for s in spheres]
    if len(set(names)) != len(names):
        raise ConfigError(source, "sphere names repeat", name)
    if not any(s.is_finger for s in spheres):
        raise ConfigError(source, f"no sphere named {FINGERTIP_PREFIX}*", name)
    return GripperGeometry(name, str(table.get("title", name)), tcp, tuple(spheres))


def load_grippers(path: str | Path | None = None) -> dict[str, GripperGeometry]:
    """Every gripper of a gripper TOML file (default: the bundled one), by name.

    Raises:
        ConfigError: The file is unreadable, not TOML, or a table is malformed.
    """
    p = Path(path) if path is not None else _data_path()
    try:
        data = toml_loads(p.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, tomllib.TOMLDecodeError) as exc:
        raise ConfigError(str(p), f"cannot read gripper geometry: {exc}") from None
    return {name: _parse(name, table, str(p)) for name, table in data.items()}


@lru_cache(maxsize=1)
def _bundled() -> dict[str, GripperGeometry]:
    return load_grippers()


def gripper_names() -> tuple[str, ...]:
    """The registered gripper names, sorted."""
    return tuple(sorted(_bundled()))


def gripper_geometry(name: str) -> GripperGeometry:
    """The geometry registered as ``name``.

    Raises:
        UnknownNameError: ``name`` is not registered (the error lists the choices).
    """
    grippers = _bundled()
    if name not in grippers:
        raise UnknownNameError("gripper", str(name), grippers)
    return grippers[name]


def gripper_spheres(name: str, mount_m: float = 0.0) -> tuple[SphereSpec, ...]:
    """The spheres of gripper ``name`` on the flange link, ``mount_m`` further out."""
    return tuple(
        SphereSpec(
            s.name,
            s.link,
            (s.offset_m[0], s.offset_m[1], s.offset_m[2] + mount_m),
            s.radius_m,
            s.is_finger,
        )
        for s in gripper_geometry(name).spheres
    )
