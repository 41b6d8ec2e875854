"""Plane geometry of the simulated bag: its own frame, polygons, labels, areas.

The bag frame has its origin at the centre of the bag's current outline, the
``u`` axis along the opening edge and the ``v`` axis from the bottom seam
toward the opening (the opening edge is at ``v = +length/2``). A base-frame
point is ``centre + R(yaw) @ (u, v)``: at yaw 0 the ``u`` axis is the base
``+x`` axis and the opening faces ``+y`` (sideways, where the iiwa reaches
across the whole width; straight out from the base it reaches less far). Response surfaces are written in *normalised* bag coordinates,
``u_n = u / (width / 2)``, ``v_n = v / (length / 2)`` of the current outline, so
they do not depend on where the bag lies or how it is turned.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class BagPose:
    """Where the bag lies on the table: centre (x, y) in metres, yaw in radians."""

    x_m: float
    y_m: float
    yaw_rad: float

    def rotation(self) -> np.ndarray:
        """(2, 2) matrix from bag-frame (u, v) to base-frame (x, y) directions."""
        c, s = math.cos(self.yaw_rad), math.sin(self.yaw_rad)
        return np.array([[c, -s], [s, c]])

    def to_base(self, uv_m: np.ndarray) -> np.ndarray:
        """(N, 2) bag-frame points to (N, 2) base-frame (x, y), metres."""
        uv_m = np.atleast_2d(np.asarray(uv_m, dtype=float))
        return uv_m @ self.rotation().T + np.array([self.x_m, self.y_m])

    def to_bag(self, xy_m: np.ndarray) -> np.ndarray:
        """(N, 2) base-frame (x, y) to (N, 2) bag-frame (u, v), metres."""
        xy_m = np.atleast_2d(np.asarray(xy_m, dtype=float))
        return (xy_m - np.array([self.x_m, self.y_m])) @ self.rotation()

    def to_dict(self) -> dict[str, float]:
        """JSON-ready dict."""
        return {"x_m": self.x_m, "y_m": self.y_m, "yaw_rad": self.yaw_rad}


def rectangle_uv(width_m: float, length_m: float) -> np.ndarray:
    """(4, 2) corners of the outline, counter-clockwise, bag frame, metres."""
    hw, hl = width_m / 2.0, length_m / 2.0
    return np.array([[-hw, -hl], [hw, -hl], [hw, hl], [-hw, hl]])


def polygon_area(points: np.ndarray) -> float:
    """Area of a simple polygon (N, 2) by the shoelace formula (units squared)."""
    p = np.asarray(points, dtype=float)
    if len(p) < 3:
        return 0.0
    x, y = p[:, 0], p[:, 1]
    return float(abs(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1))) / 2.0)


def point_in_polygon(point: np.ndarray, polygon: np.ndarray) -> bool:
    """True when ``point`` (2,) lies inside ``polygon`` (N, 2) (even-odd rule)."""
    x, y = float(point[0]), float(point[1])
    inside = False
    n = len(polygon)
    for k in range(n):
        x1, y1 = polygon[k]
        x2, y2 = polygon[(k + 1) % n]
        if (y1 > y) != (y2 > y):
            x_cross = x1 + (y - y1) * (x2 - x1) / (y2 - y1)
            if x < x_cross:
                inside = not inside
    return inside


def distance_to_polygon_edge(point: np.ndarray, polygon: np.ndarray) -> float:
    """Shortest distance from ``point`` to the outline of ``polygon``."""
    p = np.asarray(point, dtype=float)
    best = math.inf
    n = len(polygon)
    for k in range(n):
        a, b = polygon[k], polygon[(k + 1) % n]
        ab = b - a
        t = float(np.clip(np.dot(p - a, ab) / max(np.dot(ab, ab), 1e-18), 0.0, 1.0))
        best = min(best, float(np.linalg.norm(p - (a + t * ab))))
    return best
