"""Pinhole camera intrinsics of the colour image, and their JSON form.

The intrinsics JSON is what ``bagbot perceive --intrinsics`` and the files
camera read, and what ``save_frame`` and the RealSense source produce:
``{"width", "height", "fx", "fy", "ppx", "ppy", "coeffs"?}`` (pixels).
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from plugins.errors import ConfigError, InvalidValueError


@dataclass(frozen=True)
class CameraIntrinsics:
    """Pinhole intrinsics of the colour image (no distortion is applied).

    Attributes:
        width, height: Image size, pixels.
        fx, fy: Focal lengths, pixels.
        ppx, ppy: Principal point, pixels.
        coeffs: Distortion coefficients as reported (kept, not applied; the
            RealSense colour stream is rectified).
    """

    width: int
    height: int
    fx: float
    fy: float
    ppx: float
    ppy: float
    coeffs: tuple[float, ...] = field(default=(), compare=False)

    def __post_init__(self) -> None:
        for name in ("width", "height"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
                raise InvalidValueError(name, value, "an integer number of pixels")
            if value < 1:
                raise InvalidValueError(name, value, "an image size >= 1 pixel")
            object.__setattr__(self, name, int(value))
        for name in ("fx", "fy", "ppx", "ppy"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(
                value, (int, float, np.floating, np.integer)
            ):
                raise InvalidValueError(name, value, "a number of pixels")
            value = float(value)
            if not math.isfinite(value):
                raise InvalidValueError(name, value, "a finite number of pixels")
            object.__setattr__(self, name, value)
        if self.fx <= 0 or self.fy <= 0:
            raise InvalidValueError("fx/fy", (self.fx, self.fy), "focal lengths > 0")
        object.__setattr__(self, "coeffs", tuple(float(c) for c in self.coeffs))

    @property
    def matrix(self) -> np.ndarray:
        """The 3x3 camera matrix K."""
        return np.array(
            [[self.fx, 0.0, self.ppx], [0.0, self.fy, self.ppy], [0.0, 0.0, 1.0]]
        )

    @property
    def shape(self) -> tuple[int, int]:
        """(height, width), as numpy arrays are indexed."""
        return (self.height, self.width)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict."""
        out: dict[str, Any] = {
            "width": self.width,
            "height": self.height,
            "fx": self.fx,
            "fy": self.fy,
            "ppx": self.ppx,
            "ppy": self.ppy,
        }
        if self.coeffs:
            out["coeffs"] = list(self.coeffs)
        return out

    @classmethod
    def from_dict(
        cls, data: dict[str, Any], source: str = "<dict>"
    ) -> CameraIntrinsics:
        """Build from a dict with width, height, fx, fy, ppx, ppy (coeffs optional)."""
        if not isinstance(data, dict):
            raise ConfigError(source, f"expected a JSON object, got {data!r}")
        missing = [
            k for k in ("width", "height", "fx", "fy", "ppx", "ppy") if k not in data
        ]
        if missing:
            raise ConfigError(
                source, f"missing key(s) {', '.join(missing)}", missing[0]
            )
        extra = set(data) - {
            "width",
            "height",
            "fx",
            "fy",
            "ppx",
            "ppy",
            "coeffs",
            "model",
        }
        if extra:
            raise ConfigError(source, f"unknown key(s) {', '.join(sorted(extra))}")
        try:
            return cls(
                width=data["width"],
                height=data["height"],
                fx=data["fx"],
                fy=data["fy"],
                ppx=data["ppx"],
                ppy=data["ppy"],
                coeffs=tuple(data.get("coeffs", ())),
            )
        except InvalidValueError as exc:
            raise ConfigError(source, str(exc), exc.name) from exc

    @classmethod
    def from_json(cls, path: str | Path) -> CameraIntrinsics:
        """Read an intrinsics JSON file (the keys of :meth:`to_dict`)."""
        path = Path(path)
        try:
            data = json.loads(path.read_text())
        except FileNotFoundError:
            raise ConfigError(str(path), "intrinsics file not found") from None
        except (OSError, UnicodeDecodeError) as exc:
            raise ConfigError(str(path), f"cannot read ({exc})") from None
        except json.JSONDecodeError as exc:
            raise ConfigError(str(path), f"not valid JSON ({exc})") from None
        return cls.from_dict(data, source=str(path))

    def to_json(self, path: str | Path | None = None) -> str:
        """The JSON text; written to ``path`` too when given."""
        text = json.dumps(self.to_dict(), indent=2)
        if path is not None:
            Path(path).write_text(text + "\n")
        return text

    def scaled(self, width: int, height: int) -> CameraIntrinsics:
        """The same camera at another resolution (focal and centre scaled)."""
        sx, sy = width / self.width, height / self.height
        return CameraIntrinsics(
            width, height, self.fx * sx, self.fy * sy, self.ppx * sx, self.ppy * sy
        )
