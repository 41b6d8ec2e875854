"""Synthetic ChArUco views with known ground truth, for the hand-eye tests.

The board image from ``cv2.aruco`` (``CharucoBoard.generateImage``) is a
plane; a pinhole camera maps it by the homography K [r1 r2 t] (times the
board-pixel-to-metre scale), which ``cv2.warpPerspective`` applies.
"""

from __future__ import annotations

import cv2
import numpy as np

from perception.geometry import CameraIntrinsics, invert_transform, make_transform
from perception.handeye import BoardSpec

PX_PER_M = 6000.0
MARGIN_PX = 120


def rot(axis: str, deg: float) -> np.ndarray:
    """A rotation matrix about x, y or z."""
    c, s = np.cos(np.radians(deg)), np.sin(np.radians(deg))
    return {
        "x": np.array([[1, 0, 0], [0, c, -s], [0, s, c]]),
        "y": np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]]),
        "z": np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]]),
    }[axis]


def render(
    spec: BoardSpec, intrinsics: CameraIntrinsics, T_camera_target: np.ndarray
) -> np.ndarray:
    """The gray image the camera sees of the board at ``T_camera_target``."""
    board = spec.image(PX_PER_M, MARGIN_PX)
    # board pixel (u, v) -> board metres ((u - margin + 0.5) / ppm, (v - margin + 0.5) / ppm)
    S = np.array(
        [
            [1 / PX_PER_M, 0, (0.5 - MARGIN_PX) / PX_PER_M],
            [0, 1 / PX_PER_M, (0.5 - MARGIN_PX) / PX_PER_M],
            [0, 0, 1],
        ]
    )
    R, t = T_camera_target[:3, :3], T_camera_target[:3, 3]
    H = intrinsics.matrix @ np.column_stack([R[:, 0], R[:, 1], t]) @ S
    img = cv2.warpPerspective(
        board,
        H,
        (intrinsics.width, intrinsics.height),
        flags=cv2.INTER_AREA,
        borderValue=180,
    )
    return img


def scene(n: int = 12, seed: int = 0):
    """Ground truth (T_base_camera, T_gripper_target) and n views (T_base_gripper, T_camera_target)."""
    rng = np.random.default_rng(seed)
    T_base_camera = make_transform(
        rot("z", -90) @ rot("x", 180), np.array([0.55, 0.02, 1.15])
    )
    T_gripper_target = make_transform(
        rot("z", 12) @ rot("x", 180), np.array([0.02, -0.03, 0.06])
    )
    views = []
    for _ in range(n):
        R = (
            rot("x", rng.uniform(-30, 30))
            @ rot("y", rng.uniform(-30, 30))
            @ rot("z", rng.uniform(-60, 60))
        )
        t = np.array(
            [rng.uniform(-0.12, 0.02), rng.uniform(-0.08, 0.0), rng.uniform(0.55, 0.8)]
        )
        T_camera_target = make_transform(R, t)
        T_base_gripper = (
            T_base_camera @ T_camera_target @ invert_transform(T_gripper_target)
        )
        views.append((T_base_gripper, T_camera_target))
    return T_base_camera, T_gripper_target, views
