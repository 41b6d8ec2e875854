"""Input checks of the planner: start configurations, target points, heights, scalings.

Every bad value raises InvalidValueError naming the value and what was
expected (NaN or infinite, below the table, outside the workspace box,
inside the joint guard band, a start whose arm is in the table).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

from motion.cell import Cell
from motion.check import PlanChecker
from motion.model import RobotModel
from motion.primitives import PRIMITIVES, Vec3, check_point
from plugins.errors import InvalidValueError
from plugins.primitives import PrimitiveName
from plugins.states import Primitive


class PlannerInput:
    """The planner's input checks, a collaborator of ``motion.planner.Planner``.

    Args:
        cell: The cell (table, workspace box, guard band, margins).
        model: The robot model (joint limits).
        checker: The plan check (its own FK places a start's spheres and TCP).
    """

    def __init__(self, cell: Cell, model: RobotModel, checker: PlanChecker) -> None:
        self.cell = cell
        self.model = model
        self.checker = checker

    def joint_q(self, name: str, q: Sequence[float]) -> NDArray[np.float64]:
        """``q`` as (7,) finite joint positions, rad, inside the guard-banded limits."""
        qa = np.asarray(q, dtype=float)
        if qa.shape != (self.model.n_joints,) or not np.all(np.isfinite(qa)):
            raise InvalidValueError(name, q, "7 finite joint positions in radians")
        lo = self.model.q_min + self.cell.guard_band_rad
        hi = self.model.q_max - self.cell.guard_band_rad
        if np.any(qa < lo) or np.any(qa > hi):
            j = int(np.argmax((qa < lo) | (qa > hi)))
            raise InvalidValueError(
                f"{name}[{j}]",
                float(qa[j]),
                f"inside the joint limits minus the guard band [{lo[j]:.4f}, {hi[j]:.4f}] rad",
            )
        return qa

    def start(self, q: Sequence[float]) -> NDArray[np.float64]:
        """A start configuration: inside the guarded limits, TCP in the box, spheres clear."""
        qa = self.joint_q("start_q", q)
        centres, tcp = self.checker.robot.points(qa[None, :])
        if not self.cell.in_workspace(tcp[0]):
            # the usual start is the home pose: then the box, not the pose, is what to fix
            home = np.allclose(qa, self.model.home_q)
            raise InvalidValueError(
                "start_q (the home pose)" if home else "start_q",
                [round(float(v), 4) for v in qa],
                f"a configuration with the TCP inside the cell's workspace box "
                f"{list(self.cell.workspace_min_m)} .. {list(self.cell.workspace_max_m)} m "
                f"(workspace_min_m / workspace_max_m); its TCP is at "
                f"{[round(float(v), 4) for v in tcp[0]]} m",
            )
        bottom = (
            centres[0, :, 2] - self.checker.robot.sphere_radii - self.cell.table_z_m
        )
        k = int(np.argmin(bottom - self.cell.table_margin_m))
        if bottom[k] < self.cell.table_margin_m:
            raise InvalidValueError(
                "start_q",
                [round(float(v), 4) for v in qa],
                f"a configuration clear of the table ({self.checker.robot.sphere_names[k]} is "
                f"{bottom[k]:.4f} m above it, margin {self.cell.table_margin_m} m)",
            )
        return qa

    def target(self, name: str, point: Sequence[float] | None) -> Vec3:
        """A bag/object point: finite, above the table, inside the workspace box."""
        xyz = check_point(name, point)
        if xyz[2] < self.cell.table_z_m:
            raise InvalidValueError(
                f"{name} z",
                xyz[2],
                f"a height >= the table plane z={self.cell.table_z_m} m",
            )
        if not self.cell.in_workspace(xyz):
            raise InvalidValueError(
                name,
                xyz,
                f"a point inside the workspace box {list(self.cell.workspace_min_m)}"
                f" .. {list(self.cell.workspace_max_m)} m",
            )
        return xyz

    def lift_z(self, name: str, z: float) -> float:
        """A lift height: finite, above the table, below the workspace top."""
        if not math.isfinite(z):
            raise InvalidValueError(name, z, "a finite height")
        if z < self.cell.table_z_m:
            raise InvalidValueError(
                name, z, f"a height >= the table plane z={self.cell.table_z_m} m"
            )
        if z > self.cell.workspace_max_m[2]:
            raise InvalidValueError(
                name,
                z,
                f"a height <= the workspace top z={self.cell.workspace_max_m[2]} m",
            )
        return z

    def complementary_point(
        self,
        primitive: Primitive | PrimitiveName,
        to_m: Sequence[float] | None,
        height_m: float | None,
    ) -> Vec3:
        """The complementary primitive's point: a LIFT height or a checked target."""
        if PRIMITIVES.spec(primitive).point == "height":  # LIFT
            if height_m is not None:
                if isinstance(height_m, bool) or not isinstance(height_m, int | float):
                    raise InvalidValueError("height_m", height_m, "a height in metres")
                z = self.lift_z("height_m", self.cell.table_z_m + float(height_m))
                return (math.nan, math.nan, z)
            if to_m is None:
                raise InvalidValueError(
                    "height_m", None, "a LIFT height (--height) or a lift point (--to)"
                )
            xyz = check_point("to_m", to_m)
            return (xyz[0], xyz[1], self.lift_z("to_m z", xyz[2]))
        if to_m is None:
            raise InvalidValueError(
                "to_m",
                None,
                f"a {primitive.value.upper()} point (x, y, z) in metres (--to)",
            )
        return self.target("to_m", to_m)
