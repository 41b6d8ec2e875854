"""Rigid transforms as 4x4 homogeneous numpy arrays (metres, radians).

``T_a_b`` maps points given in frame b to frame a: ``p_a = R @ p_b + t``.
"""

from __future__ import annotations

import math

import numpy as np

from plugins.errors import InvalidValueError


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
