"""The simulated task state, read from the physics (never from the camera).

The tests compare perception's classification of rendered frames with it.
Measured on the cloth and the cube in metres, by the rules of Eq. 1:

* the bag's area: the table-plane area its triangles cover (a 4 mm raster of
  their projections), against the profile's A_th;
* the opening: the area of the hull of the labels whose side faces up,
  against A_oth;
* the object in the opening: the cube's centre inside that hull;
* the mouth's gap, beside them (the state does not use it): the table-plane
  area between the two panels' rims, the polygon of the top rim from one
  side seam to the other and the bottom rim back. The labels' hull is what a
  camera measures, and labels of one panel alone lying in an arc give it an
  area; the gap is nil when the rims lie together, wherever they were moved;
* carried: no cloth vertex within 3 cm of the table; success when the cube
  left the table with it: more than 3 cm up, above the carried cloth's
  footprint and within its height (a cube flung off the table is not carried),
  and not touched by the arm or gripper (a CLOSE beside the cube may pinch
  the cube itself: the hand carries it then, not the bag). A cube squeezed
  through a layer of cloth touches only cloth and is not told apart.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from bagbot.physics.bag import face_normals_z, polygon_area_m2
from bagbot.physics.sim import CellSim
from perception.profiles import BagProfile
from plugins.states import TaskState

#: Raster cell of the covered-area measure, metres.
RASTER_M = 0.004


@dataclass(frozen=True)
class Truth:
    """The physics' state and the measures it follows from (m^2, m)."""

    state: TaskState
    bag_area_m2: float
    opening_area_m2: float
    cube_in_opening: bool
    carried: bool
    mouth_gap_m2: float = 0.0
    cube_in_hand: bool = False

    def to_dict(self) -> dict[str, object]:
        """JSON-ready fields."""
        return {
            "state": self.state.label,
            "bag_area_m2": round(self.bag_area_m2, 5),
            "opening_area_m2": round(self.opening_area_m2, 6),
            "mouth_gap_m2": round(self.mouth_gap_m2, 6),
            "cube_in_opening": self.cube_in_opening,
            "carried": self.carried,
            "cube_in_hand": self.cube_in_hand,
        }


def _cross2(u: NDArray[np.float64], v: NDArray[np.float64]) -> NDArray[np.float64]:
    """Z of the cross product of 2-D vector ``u`` with each row of ``v`` (N, 2)."""
    return u[0] * v[:, 1] - u[1] * v[:, 0]


def covered_area_m2(
    points_m: NDArray[np.float64], triangles: NDArray[np.int64]
) -> float:
    """Table-plane area covered by the triangles' projections, m^2 (raster)."""
    xy = points_m[:, :2]
    lo = xy.min(axis=0) - RASTER_M
    n = np.ceil((xy.max(axis=0) + RASTER_M - lo) / RASTER_M).astype(int) + 1
    gx, gy = np.meshgrid(
        lo[0] + RASTER_M * (np.arange(n[0]) + 0.5),
        lo[1] + RASTER_M * (np.arange(n[1]) + 0.5),
    )
    grid = np.stack([gx.ravel(), gy.ravel()], axis=1)
    covered = np.zeros(len(grid), dtype=bool)
    for a, b, c in triangles:
        pa, pb, pc = xy[a], xy[b], xy[c]
        box_lo = np.minimum(np.minimum(pa, pb), pc)
        box_hi = np.maximum(np.maximum(pa, pb), pc)
        sel = np.flatnonzero(
            (grid[:, 0] >= box_lo[0])
            & (grid[:, 0] <= box_hi[0])
            & (grid[:, 1] >= box_lo[1])
            & (grid[:, 1] <= box_hi[1])
        )
        if sel.size == 0:
            continue
        p = grid[sel]
        d1 = _cross2(pb - pa, p - pa)
        d2 = _cross2(pc - pb, p - pb)
        d3 = _cross2(pa - pc, p - pc)
        neg = (d1 < 0) | (d2 < 0) | (d3 < 0)
        pos = (d1 > 0) | (d2 > 0) | (d3 > 0)
        covered[sel[~(neg & pos)]] = True
    return float(covered.sum() * RASTER_M**2)


def mouth_gap_m2(
    points_m: NDArray[np.float64],
    mouth_top: NDArray[np.int64],
    mouth_bottom: NDArray[np.int64],
) -> float:
    """Table-plane area between the rims, m^2: top rim out, bottom rim back (shoelace).

    The rims' end vertices are the side seams, which both panels share.
    """
    ring = np.concatenate([mouth_top, mouth_bottom[::-1][1:-1]])
    x, y = points_m[ring, 0], points_m[ring, 1]
    return float(abs(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1))) / 2)


def _inside(point: NDArray[np.float64], hull_points: NDArray[np.float64]) -> bool:
    from matplotlib.path import Path as MplPath
    from scipy.spatial import ConvexHull, QhullError

    if len(hull_points) < 3:
        return False
    try:
        hull = ConvexHull(hull_points)
    except QhullError:
        return False
    return bool(MplPath(hull_points[hull.vertices]).contains_point(point))


def true_state(sim: CellSim, profile: BagProfile, table_z_m: float) -> Truth:
    """The task state of the simulation now (see module docstring)."""
    mesh = sim.bag
    assert mesh is not None
    p = sim.bag_positions()
    cube = sim.cube_position()
    carried = bool(np.all(p[:, 2] > table_z_m + 0.03))
    in_hand = sim.cube_in_hand()
    if carried:
        cube_up = bool(cube[2] > table_z_m + 0.03)
        with_bag = _inside(cube[:2], p[:, :2]) and bool(
            p[:, 2].min() - 0.03 <= cube[2] <= p[:, 2].max() + 0.03
        )
        bagged = cube_up and with_bag and not in_hand
        state = TaskState.SUCCESS if bagged else TaskState.FAILURE
        return Truth(state, 0.0, 0.0, False, True, cube_in_hand=in_hand)
    gap = mouth_gap_m2(p, mesh.mouth_top, mesh.mouth_bottom)
    area = covered_area_m2(p, mesh.triangles)
    up = face_normals_z(p, mesh.label_faces) > 0.0
    labels = p[mesh.labels[up], :2]
    opening = polygon_area_m2(labels)
    in_opening = _inside(cube[:2], labels)
    if area < profile.area_threshold_m2:
        state = TaskState.FOLDED
    elif opening < profile.opening_threshold_m2:
        state = TaskState.EXPANDED
    elif in_opening:
        state = TaskState.OBJECT_IN_OPENING
    else:
        state = TaskState.OPENED
    return Truth(state, area, opening, in_opening, False, gap, cube_in_hand=in_hand)
