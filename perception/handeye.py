"""Hand-eye calibration of the fixed cell camera (eye-to-hand) with a ChArUco board.

A ChArUco board is fixed to the gripper flange; the arm visits several poses.
At each one we record the flange pose in the base frame, ``T_base_gripper``
(from the arm's forward kinematics), and the board pose in the camera frame,
``T_camera_target`` (ChArUco corners from :mod:`cv2.aruco`, then
``cv2.solvePnP``). The camera is fixed, the board is fixed to the gripper, so
for every sample

    T_base_camera @ T_camera_target = T_base_gripper @ T_gripper_target.

``cv2.calibrateHandEye`` solves the eye-in-hand form; for eye-to-hand its
documentation says to pass the *inverse* gripper poses (base-to-gripper) in
place of gripper-to-base, and the solution is then camera-to-base, i.e.
``T_base_camera``. The residual is how far the two sides of the equation
disagree on where the board is, in the base frame (translation, metres) and
in orientation (degrees), over all samples.

OpenCV (opencv-python-headless) provides the ArUco/ChArUco detector, PnP and
the hand-eye solvers.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import cv2
import numpy as np
from numpy.typing import NDArray

from perception.errors import PerceptionError
from perception.geometry import CameraIntrinsics, invert_transform, make_transform
from plugins.errors import InvalidValueError

log = logging.getLogger(__name__)

METHODS = {
    "tsai": cv2.CALIB_HAND_EYE_TSAI,
    "park": cv2.CALIB_HAND_EYE_PARK,
    "horaud": cv2.CALIB_HAND_EYE_HORAUD,
    "andreff": cv2.CALIB_HAND_EYE_ANDREFF,
    "daniilidis": cv2.CALIB_HAND_EYE_DANIILIDIS,
}


class BoardNotFoundError(PerceptionError):
    """Too few ChArUco corners were found in an image to estimate the board pose."""

    def __init__(self, found: int, needed: int, where: str = "image") -> None:
        self.found = found
        self.needed = needed
        super().__init__(
            f"{where}: found {found} ChArUco corners, need at least {needed} "
            "(is the board in view, lit and in focus?)"
        )


class HandEyeError(PerceptionError):
    """The calibration cannot be solved from the samples given."""


@dataclass(frozen=True)
class BoardSpec:
    """A ChArUco board: squares, sizes (metres) and ArUco dictionary."""

    squares_x: int = 7
    squares_y: int = 5
    square_m: float = 0.04
    marker_m: float = 0.03
    dictionary: str = "DICT_5X5_100"
    min_corners: int = 6

    def __post_init__(self) -> None:
        if self.squares_x < 3 or self.squares_y < 3:
            raise InvalidValueError(
                "squares", (self.squares_x, self.squares_y), ">= 3 x 3 squares"
            )
        if not 0.0 < self.marker_m < self.square_m:
            raise InvalidValueError(
                "marker_m", self.marker_m, f"0 < marker_m < square_m={self.square_m}"
            )
        if not hasattr(cv2.aruco, self.dictionary):
            raise InvalidValueError(
                "dictionary",
                self.dictionary,
                "an OpenCV ArUco dictionary name, e.g. DICT_5X5_100",
            )

    def board(self) -> Any:
        """The cv2.aruco.CharucoBoard."""
        dictionary = cv2.aruco.getPredefinedDictionary(
            getattr(cv2.aruco, self.dictionary)
        )
        return cv2.aruco.CharucoBoard(
            (self.squares_x, self.squares_y), self.square_m, self.marker_m, dictionary
        )

    def image(self, px_per_m: float = 5000.0, margin_px: int = 0) -> NDArray[np.uint8]:
        """The printable board, ``px_per_m`` pixels per metre (+ a white margin)."""
        w = round(self.squares_x * self.square_m * px_per_m) + 2 * margin_px
        h = round(self.squares_y * self.square_m * px_per_m) + 2 * margin_px
        return self.board().generateImage((w, h), marginSize=margin_px)


@dataclass(frozen=True)
class BoardDetection:
    """The board's pose in one image.

    Attributes:
        T_camera_target: (4, 4) board frame to camera frame, metres.
        n_corners: ChArUco corners used.
        reprojection_px: RMS reprojection error of those corners, pixels.
    """

    T_camera_target: NDArray[np.float64]
    n_corners: int
    reprojection_px: float


def detect_board(
    image: NDArray[Any],
    intrinsics: CameraIntrinsics,
    spec: BoardSpec | None = None,
    where: str = "image",
) -> BoardDetection:
    """Find the ChArUco board in ``image`` (gray or BGR) and solve its pose (PnP)."""
    spec = spec or BoardSpec()
    img = np.asarray(image)
    if img.ndim == 3:
        img = cv2.cvtColor(img, cv2.COLOR_BGR2GRAY)
    if img.dtype != np.uint8:
        raise InvalidValueError("image dtype", img.dtype, "uint8")
    board = spec.board()
    corners, ids, _, _ = cv2.aruco.CharucoDetector(board).detectBoard(img)
    n = 0 if ids is None else len(ids)
    if n < spec.min_corners:
        raise BoardNotFoundError(n, spec.min_corners, where)
    obj, pix = board.matchImagePoints(corners, ids)
    K = intrinsics.matrix
    dist = np.zeros(5)
    ok, rvec, tvec = cv2.solvePnP(obj, pix, K, dist, flags=cv2.SOLVEPNP_ITERATIVE)
    if not ok:
        raise BoardNotFoundError(n, spec.min_corners, f"{where} (PnP failed)")
    proj, _ = cv2.projectPoints(obj, rvec, tvec, K, dist)
    rms = float(
        np.sqrt(
            np.mean(np.sum((proj.reshape(-1, 2) - pix.reshape(-1, 2)) ** 2, axis=1))
        )
    )
    R, _ = cv2.Rodrigues(rvec)
    return BoardDetection(make_transform(R, tvec.ravel()), n, rms)


@dataclass(frozen=True)
class HandEyeSample:
    """One calibration pose: flange in base, board in camera (both 4x4, metres)."""

    T_base_gripper: NDArray[np.float64]
    T_camera_target: NDArray[np.float64]


@dataclass(frozen=True)
class HandEyeResult:
    """The calibration and how well it explains the samples.

    Attributes:
        T_base_camera: (4, 4) camera frame to base frame.
        T_gripper_target: (4, 4) board frame to flange frame (the mount).
        residual_m: Per sample, base-frame distance between the board origin
            seen through the camera and through the arm, metres.
        residual_deg: Per sample, angle between those two board orientations.
        method: The OpenCV solver used.
    """

    T_base_camera: NDArray[np.float64]
    T_gripper_target: NDArray[np.float64]
    residual_m: NDArray[np.float64]
    residual_deg: NDArray[np.float64]
    method: str
    extra: dict[str, Any] = field(default_factory=dict)

    @property
    def rms_m(self) -> float:
        """RMS translation residual, metres."""
        return float(np.sqrt(np.mean(self.residual_m**2)))

    @property
    def rms_deg(self) -> float:
        """RMS rotation residual, degrees."""
        return float(np.sqrt(np.mean(self.residual_deg**2)))

    def summary(self) -> dict[str, Any]:
        """JSON/TOML-ready figures."""
        return {
            "method": self.method,
            "samples": int(self.residual_m.size),
            "rms_residual_mm": round(1000 * self.rms_m, 3),
            "max_residual_mm": round(1000 * float(np.max(self.residual_m)), 3),
            "rms_residual_deg": round(self.rms_deg, 4),
            "max_residual_deg": round(float(np.max(self.residual_deg)), 4),
        }


def _rotation_angle_deg(R: NDArray[np.float64]) -> float:
    c = (np.trace(R) - 1.0) / 2.0
    return math.degrees(math.acos(float(np.clip(c, -1.0, 1.0))))


def _mean_transform(Ts: Sequence[NDArray[np.float64]]) -> NDArray[np.float64]:
    """Chordal mean of rigid transforms (rotation projected back onto SO(3))."""
    R_sum = sum(T[:3, :3] for T in Ts)
    U, _, Vt = np.linalg.svd(R_sum)
    R = U @ np.diag([1.0, 1.0, np.sign(np.linalg.det(U @ Vt))]) @ Vt
    t = np.mean([T[:3, 3] for T in Ts], axis=0)
    return make_transform(R, t)


def solve_eye_to_hand(
    samples: Sequence[HandEyeSample], method: str = "park"
) -> HandEyeResult:
    """Solve T_base_camera from flange poses and board detections (>= 3 samples)."""
    if method not in METHODS:
        raise InvalidValueError("method", method, f"one of {', '.join(METHODS)}")
    if len(samples) < 3:
        raise HandEyeError(
            f"hand-eye calibration needs at least 3 poses, got {len(samples)} (10-20 recommended)"
        )
    T_gripper_base = [
        invert_transform(np.asarray(s.T_base_gripper, dtype=float)) for s in samples
    ]
    T_cam_target = [np.asarray(s.T_camera_target, dtype=float) for s in samples]
    rotations = [
        _rotation_angle_deg(T_gripper_base[0][:3, :3].T @ T[:3, :3])
        for T in T_gripper_base[1:]
    ]
    if max(rotations) < 5.0:
        raise HandEyeError(
            f"the flange orientations differ by at most {max(rotations):.2f} deg; "
            "rotate the flange by 20-40 deg about different axes between poses"
        )
    # Eye-to-hand: base->gripper goes where OpenCV expects gripper->base.
    R, t = cv2.calibrateHandEye(
        [T[:3, :3] for T in T_gripper_base],
        [T[:3, 3] for T in T_gripper_base],
        [T[:3, :3] for T in T_cam_target],
        [T[:3, 3] for T in T_cam_target],
        method=METHODS[method],
    )
    T_base_camera = make_transform(np.asarray(R), np.asarray(t).ravel())
    if not np.all(np.isfinite(T_base_camera)):
        raise HandEyeError(
            f"solver {method!r} returned no finite solution (degenerate poses?)"
        )
    T_gripper_target = _mean_transform(
        [
            invert_transform(np.asarray(s.T_base_gripper)) @ T_base_camera @ Tc
            for s, Tc in zip(samples, T_cam_target, strict=True)
        ]
    )
    res_m, res_deg = [], []
    for s, Tc in zip(samples, T_cam_target, strict=True):
        via_camera = T_base_camera @ Tc
        via_arm = np.asarray(s.T_base_gripper) @ T_gripper_target
        res_m.append(float(np.linalg.norm(via_camera[:3, 3] - via_arm[:3, 3])))
        res_deg.append(_rotation_angle_deg(via_camera[:3, :3].T @ via_arm[:3, :3]))
    result = HandEyeResult(
        T_base_camera, T_gripper_target, np.array(res_m), np.array(res_deg), method
    )
    log.info("hand-eye (%s): %s", method, result.summary())
    return result


def best_of_methods(
    samples: Sequence[HandEyeSample], methods: Sequence[str] = tuple(METHODS)
) -> HandEyeResult:
    """Solve with each method; keep the one with the smallest RMS residual."""
    results = [solve_eye_to_hand(samples, m) for m in methods]
    best = min(results, key=lambda r: r.rms_m + 0.001 * r.rms_deg)
    return HandEyeResult(
        best.T_base_camera,
        best.T_gripper_target,
        best.residual_m,
        best.residual_deg,
        best.method,
        {"all_methods": {r.method: r.summary() for r in results}},
    )


# ---------------------------------------------------------------- the cell config file


def _toml_value(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        return (
            repr(value)
            if math.isfinite(value)
            else ("nan" if math.isnan(value) else ("inf" if value > 0 else "-inf"))
        )
    if isinstance(value, str):
        return '"' + value.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(value, list | tuple):
        return "[" + ", ".join(_toml_value(v) for v in value) + "]"
    raise InvalidValueError("TOML value", value, "a number, string, bool or list")


def dump_toml(data: dict[str, Any]) -> str:
    """A TOML document for top-level scalars and one level of tables (what the cell file holds)."""
    lines = [
        f"{k} = {_toml_value(v)}" for k, v in data.items() if not isinstance(v, dict)
    ]
    for name, table in data.items():
        if not isinstance(table, dict):
            continue
        lines += ["", f"[{name}]"]
        lines += [
            f"{k} = {_toml_value(v)}"
            for k, v in table.items()
            if not isinstance(v, dict)
        ]
        for sub, inner in table.items():
            if isinstance(inner, dict):
                lines += ["", f"[{name}.{sub}]"] + [
                    f"{k} = {_toml_value(v)}" for k, v in inner.items()
                ]
    return "\n".join(lines).lstrip("\n") + "\n"


def update_cell_config(
    existing: dict[str, Any],
    result: HandEyeResult,
    intrinsics: CameraIntrinsics,
    board: BoardSpec,
) -> dict[str, Any]:
    """The cell config with ``[camera]`` set from the calibration and a ``[calibration]`` record.

    Other tables (``[cell]``, ``[driver]``, ``[gripper]``) are kept as they are.
    """
    data = {k: (dict(v) if isinstance(v, dict) else v) for k, v in existing.items()}
    camera = dict(data.get("camera", {}))
    for key in ("position_m", "rpy_rad"):
        camera.pop(key, None)  # T_base_camera overrides them; keep one truth
    camera.update(
        width=int(intrinsics.width),
        height=int(intrinsics.height),
        fx=float(intrinsics.fx),
        fy=float(intrinsics.fy),
        ppx=float(intrinsics.ppx),
        ppy=float(intrinsics.ppy),
        T_base_camera=[[float(v) for v in row] for row in result.T_base_camera],
    )
    data["camera"] = camera
    data["calibration"] = {
        **result.summary(),
        "T_gripper_target": [
            [float(v) for v in row] for row in result.T_gripper_target
        ],
        "board": [board.squares_x, board.squares_y],
        "square_m": board.square_m,
        "marker_m": board.marker_m,
        "dictionary": board.dictionary,
    }
    return data
