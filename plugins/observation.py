"""What perception hands to the rest of the system: pose points and observations."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

from plugins.errors import InvalidValueError
from plugins.states import TaskState


def _finite(name: str, values: tuple[float, ...]) -> None:
    if not all(math.isfinite(v) for v in values):
        raise InvalidValueError(name, values, "finite numbers (no NaN or inf)")


@dataclass(frozen=True)
class PosePoint:
    """A point the robot may act at.

    Attributes:
        pixel_uv: (u, v) pixel coordinates in the colour image, pixels.
        position_m: (x, y, z) in the robot's base frame, metres, or None when
            no depth was available (a colour-only perception).
        label: Optional tag ("grid", "edge", "drag", "object", "place", ...).
    """

    pixel_uv: tuple[float, float]
    position_m: tuple[float, float, float] | None = None
    label: str = ""

    def __post_init__(self) -> None:
        uv = tuple(float(v) for v in self.pixel_uv)
        if len(uv) != 2:
            raise InvalidValueError("pixel_uv", self.pixel_uv, "two numbers (u, v)")
        _finite("pixel_uv", uv)
        object.__setattr__(self, "pixel_uv", uv)
        if self.position_m is not None:
            xyz = tuple(float(v) for v in self.position_m)
            if len(xyz) != 3:
                raise InvalidValueError(
                    "position_m", self.position_m, "three numbers (x, y, z) in metres"
                )
            _finite("position_m", xyz)
            object.__setattr__(self, "position_m", xyz)

    def to_dict(self) -> dict[str, Any]:
        """A JSON-ready dict (``pixel`` and ``base_m``)."""
        out: dict[str, Any] = {"pixel": list(self.pixel_uv)}
        if self.position_m is not None:
            out["base_m"] = list(self.position_m)
        if self.label:
            out["label"] = self.label
        return out

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> PosePoint:
        """Inverse of :meth:`to_dict`."""
        base = data.get("base_m")
        return cls(
            pixel_uv=tuple(data["pixel"]),  # type: ignore[arg-type]
            position_m=tuple(base) if base is not None else None,  # type: ignore[arg-type]
            label=str(data.get("label", "")),
        )


@dataclass(frozen=True)
class Observation:
    """The task state seen in one frame, with its areas and afforded points.

    Attributes:
        state: The classified task state (Eq. 1).
        bag_area_px: Bag contour area, pixels.
        opening_area_px: Opening area (Algorithm 2 or polygon), pixels.
        cube_area_px: Area of the object, pixels.
        primary_points: P_s, the points of the primary primitive.
        complementary_points: D_s, the points/targets of the complementary one.
        object_point: Where the object is, if seen.
        reason: Why the classifier chose ``state`` (always set).
        timestamp_s: Frame time, seconds.
    """

    state: TaskState
    bag_area_px: float = 0.0
    opening_area_px: float = 0.0
    cube_area_px: float = 0.0
    primary_points: tuple[PosePoint, ...] = ()
    complementary_points: tuple[PosePoint, ...] = ()
    object_point: PosePoint | None = None
    reason: str = ""
    timestamp_s: float = 0.0
    extras: dict[str, Any] = field(default_factory=dict, compare=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "state", TaskState.parse(self.state))
        for name in ("bag_area_px", "opening_area_px", "cube_area_px"):
            value = float(getattr(self, name))
            if not math.isfinite(value) or value < 0:
                raise InvalidValueError(name, value, "a finite area >= 0 pixels")
            object.__setattr__(self, name, value)
        object.__setattr__(self, "primary_points", tuple(self.primary_points))
        object.__setattr__(
            self, "complementary_points", tuple(self.complementary_points)
        )

    def summary(self) -> dict[str, Any]:
        """A compact JSON-ready summary for logs."""
        return {
            "state": self.state.label,
            "bag_area": self.bag_area_px,
            "opening_area": self.opening_area_px,
            "cube_area": self.cube_area_px,
            "n_primary": len(self.primary_points),
            "n_complementary": len(self.complementary_points),
            "reason": self.reason,
        }

    def to_dict(self) -> dict[str, Any]:
        """A full JSON-ready dict, points included."""
        out = self.summary()
        del out["n_primary"], out["n_complementary"]
        out["primary_points"] = [p.to_dict() for p in self.primary_points]
        out["complementary_points"] = [p.to_dict() for p in self.complementary_points]
        out["object_point"] = (
            self.object_point.to_dict() if self.object_point is not None else None
        )
        out["timestamp_s"] = self.timestamp_s
        return out
