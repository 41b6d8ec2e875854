"""Ready-made scenes of each task state, for tests, demos and the sim world.

A bag lies flat on the table as a rectangle (``length_m`` along its local x,
``width_m`` along local y) rotated by ``yaw_rad`` about its centre. Its
opening sits near the local +x edge; the green labels ring the opening on an
ellipse whose semi-axis across the mouth is ``mouth_halfwidth_m`` and whose
semi-axis along the bag (how far the mouth gapes) is ``gape_m``. The default
numbers give, through the default camera, areas on either side of Bag 1's
thresholds (A_th 25000 px, A_oth 150 px).
"""

from __future__ import annotations

import math
from dataclasses import replace
from typing import Any

import numpy as np

from perception.render import Scene

BAG_CENTER_M = (0.55, 0.0)
CUBE_ON_TABLE_M = (0.55, 0.30)


def _rotate(
    points: np.ndarray, yaw_rad: float, center: tuple[float, float]
) -> np.ndarray:
    c, s = math.cos(yaw_rad), math.sin(yaw_rad)
    return points @ np.array([[c, -s], [s, c]]).T + np.asarray(center)


def bag_outline(
    length_m: float,
    width_m: float,
    yaw_rad: float = 0.0,
    center: tuple[float, float] = BAG_CENTER_M,
) -> np.ndarray:
    """(4, 2) xy corners of a flat rectangular bag."""
    hl, hw = length_m / 2, width_m / 2
    local = np.array([[-hl, -hw], [hl, -hw], [hl, hw], [-hl, hw]])
    return _rotate(local, yaw_rad, center)


def opening_labels(
    length_m: float,
    mouth_halfwidth_m: float,
    gape_m: float,
    n_labels: int = 7,
    edge_inset_m: float = 0.06,
    yaw_rad: float = 0.0,
    center: tuple[float, float] = BAG_CENTER_M,
) -> tuple[np.ndarray, np.ndarray]:
    """Label centres (n, 2) on the mouth ellipse and the mouth polygon (32, 2)."""
    mouth = np.array([length_m / 2 - edge_inset_m, 0.0])
    t = np.linspace(0, 2 * math.pi, n_labels, endpoint=False) + math.pi / n_labels
    labels = mouth + np.column_stack(
        [gape_m * np.cos(t), mouth_halfwidth_m * np.sin(t)]
    )
    tt = np.linspace(0, 2 * math.pi, 32, endpoint=False)
    ring = mouth + np.column_stack(
        [0.8 * gape_m * np.cos(tt), 0.8 * mouth_halfwidth_m * np.sin(tt)]
    )
    return _rotate(labels, yaw_rad, center), _rotate(ring, yaw_rad, center)


def flat_bag_scene(
    length_m: float = 0.35,
    width_m: float = 0.35,
    gape_m: float | None = None,
    mouth_halfwidth_m: float = 0.12,
    n_labels: int = 7,
    yaw_rad: float = 0.0,
    center: tuple[float, float] = BAG_CENTER_M,
    cube_center_m: tuple[float, float] | None = CUBE_ON_TABLE_M,
) -> Scene:
    """A bag on the table; ``gape_m`` None hides the labels (closed or folded)."""
    labels = np.zeros((0, 2))
    ring = None
    if gape_m is not None:
        labels, ring = opening_labels(
            length_m,
            mouth_halfwidth_m,
            gape_m,
            n_labels,
            yaw_rad=yaw_rad,
            center=center,
        )
        if gape_m < 0.01:
            ring = None  # a slit: no interior to draw
    return Scene(
        bag_polygon_m=bag_outline(length_m, width_m, yaw_rad, center),
        label_points_m=labels,
        opening_polygon_m=ring,
        label_radius_m=0.008,
        cube_center_m=cube_center_m,
    )


def folded_scene(**kw: Any) -> Scene:
    """s0: the bag folded in half (17.5 cm x 35 cm, ~17 000 px), labels hidden."""
    return flat_bag_scene(length_m=0.175, **kw)


def expanded_scene(**kw: Any) -> Scene:
    """s1: unfolded (~34 000 px) with a barely gaping mouth (~90 px opening)."""
    return flat_bag_scene(gape_m=0.0012, **kw)


def opened_scene(**kw: Any) -> Scene:
    """s2: unfolded with the mouth open (~3 500 px opening), cube on the table."""
    return flat_bag_scene(gape_m=0.04, **kw)


def object_in_opening_scene(**kw: Any) -> Scene:
    """s3: opened, the cube standing in the mouth."""
    scene = opened_scene(cube_center_m=None, **kw)
    mouth = scene.label_points_m.mean(axis=0)
    return replace(scene, cube_center_m=(float(mouth[0]), float(mouth[1])))


def success_scene() -> Scene:
    """s4: the table is empty."""
    return Scene()


def failure_scene(cube_center_m: tuple[float, float] = BAG_CENTER_M) -> Scene:
    """s5: the bag is gone, the cube is still on the table."""
    return Scene(cube_center_m=cube_center_m)
