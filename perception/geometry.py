"""Camera geometry in plain numpy: intrinsics, poses, projection, deprojection.

Frames: the robot's base frame (metres, z up, table plane at ``table_z_m``)
and the camera's optical frame (x right in the image, y down, z forward along
the optical axis). ``T_base_camera`` (4x4) maps camera-frame points to the
base frame: ``p_base = R @ p_camera + t``. Everything is numpy so hand-eye
calibration and the sim world can reuse it.
"""

from __future__ import annotations

import json
import logging
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from perception.errors import DepthHoleError, FrameShapeError
from perception.settings_io import from_mapping, read_toml
from plugins.errors import ConfigError, InvalidValueError

log = logging.getLogger(__name__)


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


# ---------------------------------------------------------------- transforms


def rpy_to_matrix(roll_rad: float, pitch_rad: float, yaw_rad: float) -> np.ndarray:
    """Rotation Rz(yaw) @ Ry(pitch) @ Rx(roll), 3x3 (fixed-axis XYZ)."""
    cr, sr = math.cos(roll_rad), math.sin(roll_rad)
    cp, sp = math.cos(pitch_rad), math.sin(pitch_rad)
    cy, sy = math.cos(yaw_rad), math.sin(yaw_rad)
    rx = np.array([[1, 0, 0], [0, cr, -sr], [0, sr, cr]])
    ry = np.array([[cp, 0, sp], [0, 1, 0], [-sp, 0, cp]])
    rz = np.array([[cy, -sy, 0], [sy, cy, 0], [0, 0, 1]])
    return rz @ ry @ rx


def make_transform(rotation: np.ndarray, translation_m: np.ndarray) -> np.ndarray:
    """A 4x4 homogeneous transform from a 3x3 rotation and a 3-vector (m)."""
    rotation = np.asarray(rotation, dtype=float)
    translation_m = np.asarray(translation_m, dtype=float).reshape(3)
    if rotation.shape != (3, 3):
        raise InvalidValueError("rotation", rotation.shape, "a 3x3 matrix")
    T = np.eye(4)
    T[:3, :3] = rotation
    T[:3, 3] = translation_m
    return T


def check_transform(T: np.ndarray, name: str = "T", atol: float = 1e-6) -> np.ndarray:
    """Return ``T`` as a float 4x4 array; raise unless it is a rigid transform."""
    T = np.asarray(T, dtype=float)
    if T.shape != (4, 4):
        raise InvalidValueError(name, T.shape, "a 4x4 homogeneous transform")
    if not np.all(np.isfinite(T)):
        raise InvalidValueError(name, T.tolist(), "finite numbers")
    R = T[:3, :3]
    if not np.allclose(R @ R.T, np.eye(3), atol=atol) or np.linalg.det(R) < 0:
        raise InvalidValueError(name, T.tolist(), "a proper rotation in T[:3, :3]")
    if not np.allclose(T[3], [0, 0, 0, 1], atol=atol):
        raise InvalidValueError(name, T[3].tolist(), "last row [0, 0, 0, 1]")
    return T


def invert_transform(T: np.ndarray) -> np.ndarray:
    """Inverse of a rigid 4x4 transform (R^T, -R^T t)."""
    T = np.asarray(T, dtype=float)
    out = np.eye(4)
    out[:3, :3] = T[:3, :3].T
    out[:3, 3] = -T[:3, :3].T @ T[:3, 3]
    return out


def transform_points(T: np.ndarray, points_m: np.ndarray) -> np.ndarray:
    """Apply a 4x4 transform to (N, 3) points; returns (N, 3)."""
    points_m = np.asarray(points_m, dtype=float).reshape(-1, 3)
    return points_m @ T[:3, :3].T + T[:3, 3]


# ---------------------------------------------------------------- camera model


@dataclass(frozen=True)
class CameraModel:
    """A calibrated camera: intrinsics plus its pose in the robot's base frame.

    Attributes:
        intrinsics: Pinhole intrinsics of the colour (and aligned depth) image.
        T_base_camera: (4, 4) transform of camera-frame points to the base frame.
    """

    intrinsics: CameraIntrinsics
    T_base_camera: np.ndarray

    def __post_init__(self) -> None:
        if not isinstance(self.intrinsics, CameraIntrinsics):
            raise InvalidValueError(
                "intrinsics", type(self.intrinsics).__name__, "a CameraIntrinsics"
            )
        T = check_transform(self.T_base_camera, "T_base_camera").copy()
        T.setflags(write=False)
        object.__setattr__(self, "T_base_camera", T)

    @property
    def T_camera_base(self) -> np.ndarray:
        """(4, 4) transform of base-frame points to the camera frame."""
        return invert_transform(self.T_base_camera)

    @property
    def position_m(self) -> np.ndarray:
        """The optical centre in the base frame, metres."""
        return self.T_base_camera[:3, 3].copy()

    def camera_to_base(self, points_camera_m: np.ndarray) -> np.ndarray:
        """(N, 3) camera-frame points to the base frame."""
        return transform_points(self.T_base_camera, points_camera_m)

    def base_to_camera(self, points_base_m: np.ndarray) -> np.ndarray:
        """(N, 3) base-frame points to the camera frame."""
        return transform_points(self.T_camera_base, points_base_m)

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, CameraModel):
            return NotImplemented
        return self.intrinsics == other.intrinsics and np.array_equal(
            self.T_base_camera, other.T_base_camera
        )

    def __hash__(self) -> int:
        return hash((self.intrinsics, self.T_base_camera.tobytes()))

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict."""
        return {
            "intrinsics": self.intrinsics.to_dict(),
            "T_base_camera": self.T_base_camera.tolist(),
        }


def project_points(points_base_m: np.ndarray, camera: CameraModel) -> np.ndarray:
    """Project (N, 3) base-frame points to (N, 2) pixel coordinates (u, v).

    Raises:
        InvalidValueError: for a point at or behind the camera's optical centre.
    """
    points_base_m = np.asarray(points_base_m, dtype=float)
    if points_base_m.ndim != 2 or points_base_m.shape[1] != 3:
        raise InvalidValueError("points_base_m", points_base_m.shape, "shape (N, 3)")
    p = camera.base_to_camera(points_base_m)
    z = p[:, 2]
    if np.any(z <= 1e-9):
        bad = points_base_m[z <= 1e-9][0].tolist()
        raise InvalidValueError("points_base_m", bad, "points in front of the camera")
    k = camera.intrinsics
    return np.stack([k.fx * p[:, 0] / z + k.ppx, k.fy * p[:, 1] / z + k.ppy], axis=1)


def valid_depth(depth_m: np.ndarray) -> np.ndarray:
    """Boolean mask of usable depth samples: finite and > 0."""
    return np.isfinite(depth_m) & (depth_m > 0)


def window_depths(
    uv_px: np.ndarray, depth_m: np.ndarray, window: int = 5
) -> tuple[np.ndarray, np.ndarray]:
    """Median of the valid depth in a ``window`` x ``window`` box per pixel.

    Returns:
        (depths_m (N,), ok (N,) bool); ``ok`` is False where no sample in the
        window was valid (the depth there is NaN).
    """
    if window < 1 or window % 2 == 0:
        raise InvalidValueError("window", window, "an odd number of pixels >= 1")
    uv = np.asarray(uv_px, dtype=float).reshape(-1, 2)
    h, w = depth_m.shape
    half = window // 2
    cols = np.clip(np.rint(uv[:, 0]).astype(int), 0, w - 1)
    rows = np.clip(np.rint(uv[:, 1]).astype(int), 0, h - 1)
    offsets = np.arange(-half, half + 1)
    rr = np.clip(rows[:, None, None] + offsets[None, :, None], 0, h - 1)
    cc = np.clip(cols[:, None, None] + offsets[None, None, :], 0, w - 1)
    samples = depth_m[rr, cc].reshape(len(uv), -1).astype(float)
    valid = valid_depth(samples)
    count = valid.sum(axis=1)
    ok = count > 0
    # Median of the valid samples: invalid ones sort last as +inf.
    samples[~valid] = np.inf
    samples.sort(axis=1)
    idx = np.arange(len(uv))
    lo = samples[idx, np.maximum(count - 1, 0) // 2]
    hi = samples[idx, count // 2]
    depths = np.where(ok, (lo + hi) / 2.0, np.nan)
    return depths, ok


def deproject_to_camera(
    uv_px: np.ndarray, depths_m: np.ndarray, intrinsics: CameraIntrinsics
) -> np.ndarray:
    """(N, 2) pixels and (N,) depths (along the optical axis) to camera-frame (N, 3)."""
    uv = np.asarray(uv_px, dtype=float).reshape(-1, 2)
    z = np.asarray(depths_m, dtype=float).reshape(-1)
    x = (uv[:, 0] - intrinsics.ppx) / intrinsics.fx * z
    y = (uv[:, 1] - intrinsics.ppy) / intrinsics.fy * z
    return np.stack([x, y, z], axis=1)


def deproject_pixels(
    uv_px: np.ndarray, depth_m: np.ndarray, camera: CameraModel, window: int = 5
) -> np.ndarray:
    """Pixels (N, 2) plus a depth image (H, W, metres) to base-frame points (N, 3).

    The depth of each pixel is the median of the valid samples (finite, > 0) in
    a ``window`` x ``window`` box around it, so isolated holes do not matter.

    Raises:
        FrameShapeError: if the depth image does not match the intrinsics.
        DepthHoleError: if some window holds no valid depth at all.
    """
    depth_m = np.asarray(depth_m)
    if depth_m.shape != camera.intrinsics.shape:
        raise FrameShapeError(
            "depth_m",
            f"shape {depth_m.shape}",
            f"{camera.intrinsics.shape} (intrinsics)",
        )
    uv = np.asarray(uv_px, dtype=float).reshape(-1, 2)
    if not np.all(np.isfinite(uv)):
        raise InvalidValueError("uv_px", uv.tolist(), "finite pixel coordinates")
    depths, ok = window_depths(uv, depth_m, window)
    if not np.all(ok):
        raise DepthHoleError([tuple(p) for p in uv[~ok].tolist()], window)
    return camera.camera_to_base(deproject_to_camera(uv, depths, camera.intrinsics))


def plane_depth_factor(camera: CameraModel) -> np.ndarray:
    """Per-pixel factor f (H, W) such that the depth of plane z = h is (h - c_z) * f.

    A pixel's ray is ``c + s * R @ [(u-ppx)/fx, (v-ppy)/fy, 1]``; it meets the
    horizontal plane z = h at depth ``s = (h - c_z) / (R[2] . d)``. Pixels whose
    ray never goes down (R[2] . d >= 0) get NaN.
    """
    k = camera.intrinsics
    u = (np.arange(k.width, dtype=np.float64) - k.ppx) / k.fx
    v = (np.arange(k.height, dtype=np.float64) - k.ppy) / k.fy
    r = camera.T_base_camera[2, :3]
    denom = r[0] * u[None, :] + r[1] * v[:, None] + r[2]
    with np.errstate(divide="ignore"):
        factor = np.where(denom < -1e-9, 1.0 / denom, np.nan)
    return factor.astype(np.float32)


def table_points_from_pixels(
    uv_px: np.ndarray, camera: CameraModel, z_m: float
) -> np.ndarray:
    """Intersect the rays of (N, 2) pixels with the plane z = ``z_m`` (base frame)."""
    uv = np.asarray(uv_px, dtype=float).reshape(-1, 2)
    k = camera.intrinsics
    d = np.stack(
        [(uv[:, 0] - k.ppx) / k.fx, (uv[:, 1] - k.ppy) / k.fy, np.ones(len(uv))], axis=1
    )
    R = camera.T_base_camera[:3, :3]
    c = camera.T_base_camera[:3, 3]
    dz = d @ R[2]
    if np.any(dz >= -1e-9):
        raise InvalidValueError(
            "uv_px", uv[dz >= -1e-9][0].tolist(), "rays that hit the table"
        )
    s = (z_m - c[2]) / dz
    return c + (d @ R.T) * s[:, None]


# ---------------------------------------------------------------- the cell's camera

#: Height of the default camera above the table: a 35 cm x 35 cm bag (Bag 1,
#: unfolded) then covers 615^2 * 0.35^2 / 1.17^2 = 33 800 px, about A_bmax.
DEFAULT_CAMERA_HEIGHT_M = 1.17


@dataclass(frozen=True)
class CameraSettings:
    """Where the cell's camera is and what it sees; defaults: overhead RealSense.

    Attributes:
        width, height, fx, fy, ppx, ppy: Intrinsics (RealSense D4xx colour at
            640x480 has fx ~ fy ~ 615 px).
        position_m: Optical centre in the base frame, metres (above the bag
            area in front of the robot, 1.17 m over a table at z = 0).
        rpy_rad: Orientation of the optical frame in the base frame,
            Rz(yaw) Ry(pitch) Rx(roll). The default looks straight down with
            image "up" pointing away from the robot (+x) and image "right"
            toward -y.
        T_base_camera: A full 4x4 (row lists) overriding position and rpy,
            as a hand-eye calibration writes it.
    """

    width: int = 640
    height: int = 480
    fx: float = 615.0
    fy: float = 615.0
    ppx: float = 320.0
    ppy: float = 240.0
    position_m: tuple[float, float, float] = (0.55, 0.0, DEFAULT_CAMERA_HEIGHT_M)
    rpy_rad: tuple[float, float, float] = (math.pi, 0.0, -math.pi / 2)
    T_base_camera: tuple[tuple[float, float, float, float], ...] | None = None

    @property
    def intrinsics(self) -> CameraIntrinsics:
        """The intrinsics these settings describe."""
        return CameraIntrinsics(
            self.width, self.height, self.fx, self.fy, self.ppx, self.ppy
        )

    def transform(self) -> np.ndarray:
        """The 4x4 T_base_camera of these settings."""
        if self.T_base_camera is not None:
            return check_transform(np.array(self.T_base_camera, dtype=float))
        return make_transform(rpy_to_matrix(*self.rpy_rad), np.array(self.position_m))

    def model(self, intrinsics: CameraIntrinsics | None = None) -> CameraModel:
        """The CameraModel; ``intrinsics`` (e.g. read from a camera) override."""
        return CameraModel(intrinsics or self.intrinsics, self.transform())

    @classmethod
    def from_dict(cls, data: dict[str, Any], source: str = "<dict>") -> CameraSettings:
        """Build from a TOML/JSON table (keys = field names)."""
        out = from_mapping(cls, data, source)
        try:
            out.transform()
        except InvalidValueError as exc:
            raise ConfigError(source, str(exc), "T_base_camera") from exc
        return out

    @classmethod
    def from_toml(cls, path: str | Path, table: str = "camera") -> CameraSettings:
        """Read ``[camera]`` (or the top level when absent) of a TOML file."""
        data = read_toml(path)
        return cls.from_dict(data.get(table, data), source=f"{path} [{table}]")


def default_camera() -> CameraModel:
    """The cell's default overhead camera (640x480, 1.17 m above the table)."""
    return CameraSettings().model()
