"""The RGB-D frame every camera source returns and every perceiver reads.

A frame is validated once, when it is built, so the rest of the wing can trust
shapes and dtypes: colour is (H, W, 3) uint8 BGR (OpenCV order), depth is
(H, W) float32 metres along the optical axis (0 or NaN = no measurement).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from perception.errors import (
    EmptyDepthError,
    FrameDtypeError,
    FrameShapeError,
    FrameSizeMismatchError,
)
from perception.geometry import valid_depth
from perception.intrinsics import CameraIntrinsics
from plugins.errors import InvalidValueError


@dataclass(frozen=True, eq=False)
class RGBDFrame:
    """One colour image, optionally with aligned depth and intrinsics.

    Attributes:
        color_bgr: (H, W, 3) uint8, BGR channel order.
        depth_m: (H, W) float32 depth in metres aligned to the colour image,
            or None for a colour-only frame. A depth image must hold at least
            one valid sample (finite, > 0).
        intrinsics: The colour camera's intrinsics (size must match), or None.
        timestamp_s: Capture time, seconds.
    """

    color_bgr: np.ndarray
    depth_m: np.ndarray | None = None
    intrinsics: CameraIntrinsics | None = None
    timestamp_s: float = 0.0

    def __post_init__(self) -> None:
        color = self.color_bgr
        if not isinstance(color, np.ndarray):
            raise FrameDtypeError(
                "color_bgr", type(color).__name__, "a numpy array (H, W, 3) uint8"
            )
        if color.dtype != np.uint8:
            raise FrameDtypeError("color_bgr", f"dtype {color.dtype}", "uint8 (0..255)")
        if color.ndim != 3 or color.shape[2] != 3:
            raise FrameShapeError(
                "color_bgr", f"shape {color.shape}", "(H, W, 3) with 3 BGR channels"
            )
        if color.shape[0] == 0 or color.shape[1] == 0:
            raise FrameShapeError(
                "color_bgr", f"shape {color.shape}", "a non-empty image"
            )
        depth = self.depth_m
        if depth is not None:
            if not isinstance(depth, np.ndarray):
                raise FrameDtypeError(
                    "depth_m",
                    type(depth).__name__,
                    "a numpy array (H, W) float32 metres",
                )
            if depth.dtype != np.float32:
                raise FrameDtypeError(
                    "depth_m",
                    f"dtype {depth.dtype}",
                    "float32 metres (convert millimetre uint16 with depth * 0.001)",
                )
            if depth.ndim != 2:
                raise FrameShapeError("depth_m", f"shape {depth.shape}", "(H, W)")
            if depth.shape != color.shape[:2]:
                raise FrameSizeMismatchError(
                    "depth_m",
                    f"{depth.shape[1]}x{depth.shape[0]}",
                    f"the colour image's size {color.shape[1]}x{color.shape[0]}",
                )
            if not np.any(valid_depth(depth)):
                raise EmptyDepthError(
                    "depth_m", "all zero / invalid", "some finite depth > 0 m"
                )
        if self.intrinsics is not None:
            k = self.intrinsics
            if not isinstance(k, CameraIntrinsics):
                raise InvalidValueError(
                    "intrinsics", type(k).__name__, "CameraIntrinsics"
                )
            if (k.height, k.width) != color.shape[:2]:
                raise FrameSizeMismatchError(
                    "intrinsics",
                    f"{k.width}x{k.height}",
                    f"the colour image's size {color.shape[1]}x{color.shape[0]}",
                )
        ts = float(self.timestamp_s)
        if not math.isfinite(ts):
            raise InvalidValueError("timestamp_s", ts, "a finite time in seconds")
        object.__setattr__(self, "timestamp_s", ts)

    @property
    def height(self) -> int:
        """Image height, pixels."""
        return int(self.color_bgr.shape[0])

    @property
    def width(self) -> int:
        """Image width, pixels."""
        return int(self.color_bgr.shape[1])

    @property
    def has_depth(self) -> bool:
        """True when a depth image is attached."""
        return self.depth_m is not None
