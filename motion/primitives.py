"""The eight primitives as parametric sequences of Cartesian moves and gripper events.

A primitive here is geometry only: given the table frame, the gripper's
geometry, the settings and its pose point, it returns the TCP targets of its
segments (straight lines in Cartesian space), which of them are contact
segments, and when the gripper opens or closes. The planner
(``motion.planner``) servoes the controller along these lines, times them and
checks the result.

Segments per primitive (``contact`` marks the contact phase, the only time the
fingertips may come close to the table):

* GRASP (both layers): approach, descend*, [close], rise*
* SCRATCH (one layer): approach, descend* (fingertips to the bag surface),
  [close: pinch], rise*
* CLOSE (one layer at the opening, object inside): approach, descend*,
  [close], rise*
* PICK (the object): approach, descend, [close], raise
* LIFT: lift (to the height of the D_s0 point), [open: drop]
* DRAG: drag (low over the table to the placing point), [open], retreat
* PLACE: transfer (at the transfer height), lower, [open], retreat
* CARRY: carry (to the carry pose), the bag stays in the gripper

(* = contact segment.)
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

from motion.plan import GripperCommand
from motion.primitive_settings import PrimitiveSettings
from plugins.errors import InvalidValueError
from plugins.states import Primitive

Vec3 = tuple[float, float, float]

PRIMARY_PRIMITIVES: tuple[Primitive, ...] = (
    Primitive.GRASP,
    Primitive.SCRATCH,
    Primitive.PICK,
    Primitive.CLOSE,
)
COMPLEMENTARY_PRIMITIVES: tuple[Primitive, ...] = (
    Primitive.LIFT,
    Primitive.DRAG,
    Primitive.PLACE,
    Primitive.CARRY,
)
#: Primitives whose descent is a contact phase (DESIGN.md invariant 1).
CONTACT_PRIMITIVES: frozenset[Primitive] = frozenset(
    {Primitive.GRASP, Primitive.SCRATCH, Primitive.CLOSE}
)


@dataclass(frozen=True)
class TableFrame:
    """Where the table is and how close things may come to it.

    Attributes:
        table_z_m: Table plane height in the base frame, metres.
        table_margin_m: Clearance every collision sphere keeps outside contact.
        contact_margin_m: Clearance the fingertips keep during contact.
        fingertip_drop_m: How far the lowest fingertip point sits below the
            TCP when the gripper points down (negative: above it).
        free_drop_m: How far the lowest point of any gripper collision sphere
            (centre minus radius) sits below the TCP when pointing down.
    """

    table_z_m: float
    table_margin_m: float
    contact_margin_m: float
    fingertip_drop_m: float
    free_drop_m: float

    def contact_floor_tcp_m(self, settings: PrimitiveSettings) -> float:
        """Lowest TCP z of a contact target: fingertips at the contact margin + slack."""
        return (
            self.table_z_m
            + self.contact_margin_m
            + settings.contact_slack_m
            + self.fingertip_drop_m
        )

    def free_floor_tcp_m(self, settings: PrimitiveSettings) -> float:
        """Lowest TCP z of a free (non-contact) target: every sphere clear of the margin."""
        spheres = self.table_z_m + self.table_margin_m + self.free_drop_m
        tips = self.table_z_m + self.contact_margin_m + self.fingertip_drop_m
        return max(spheres, tips) + settings.free_slack_m

    def tcp_for_fingertips_m(self, height_above_table_m: float) -> float:
        """TCP z that puts the lowest fingertip ``height_above_table_m`` above the table."""
        return self.table_z_m + height_above_table_m + self.fingertip_drop_m


@dataclass(frozen=True)
class Move:
    """One segment to plan: a straight TCP line to ``target_m``.

    Attributes:
        name: Segment name ("approach", "descend", ...).
        target_m: TCP target (x, y, z), metres, base frame.
        contact: True in the contact phase of GRASP / SCRATCH / CLOSE.
        speed_factor: Multiplies the plan's speed scaling (contact moves slower).
    """

    name: str
    target_m: Vec3
    contact: bool = False
    speed_factor: float = 1.0


@dataclass(frozen=True)
class GripperStep:
    """A gripper command issued after move ``after_move`` (index within the primitive)."""

    after_move: int
    command: GripperCommand
    position: float | None = None


@dataclass(frozen=True)
class PrimitiveMoves:
    """The moves and gripper steps of one primitive, and where its TCP ends."""

    primitive: Primitive
    moves: tuple[Move, ...]
    gripper: tuple[GripperStep, ...]
    point_m: Vec3

    @property
    def end_m(self) -> Vec3:
        """The TCP position after the last move."""
        return self.moves[-1].target_m


def check_point(name: str, point: Sequence[float] | None) -> Vec3:
    """``point`` as three finite floats, or InvalidValueError naming it."""
    if point is None:
        raise InvalidValueError(name, None, "a point (x, y, z) in metres, base frame")
    try:
        xyz = tuple(float(v) for v in point)
    except (TypeError, ValueError):
        raise InvalidValueError(
            name, point, "three numbers (x, y, z) in metres"
        ) from None
    if len(xyz) != 3:
        raise InvalidValueError(name, point, "three numbers (x, y, z) in metres")
    if not all(math.isfinite(v) for v in xyz):
        raise InvalidValueError(name, xyz, "finite coordinates (no NaN or inf)")
    return xyz  # type: ignore[return-value]


def _approach_z(frame: TableFrame, s: PrimitiveSettings, point: Vec3) -> float:
    return max(
        frame.table_z_m + s.approach_height_m,
        point[2] + s.min_approach_gap_m,
        frame.free_floor_tcp_m(s),
    )


def _contact_pick(
    primitive: Primitive,
    frame: TableFrame,
    s: PrimitiveSettings,
    point: Vec3,
    fingertip_height_m: float,
) -> PrimitiveMoves:
    """Approach, descend (contact), close, rise (contact): GRASP / SCRATCH / CLOSE."""
    x, y, _ = point
    approach = (x, y, _approach_z(frame, s, point))
    bottom_z = max(
        frame.tcp_for_fingertips_m(fingertip_height_m), frame.contact_floor_tcp_m(s)
    )
    bottom_z = min(bottom_z, approach[2])
    rise_z = max(frame.tcp_for_fingertips_m(s.rise_height_m), frame.free_floor_tcp_m(s))
    rise_z = max(rise_z, bottom_z)
    moves = (
        Move("approach", approach),
        Move(
            "descend",
            (x, y, bottom_z),
            contact=True,
            speed_factor=s.contact_speed_factor,
        ),
        Move("rise", (x, y, rise_z), contact=True, speed_factor=s.contact_speed_factor),
    )
    gripper = (
        GripperStep(-1, GripperCommand.OPEN, s.gripper_open),
        GripperStep(1, GripperCommand.CLOSE, s.gripper_close),
    )
    return PrimitiveMoves(primitive, moves, gripper, point)


def grasp(frame: TableFrame, s: PrimitiveSettings, point: Vec3) -> PrimitiveMoves:
    """GRASP both layers: fingertips down to ``grasp_height_m`` above the table."""
    return _contact_pick(Primitive.GRASP, frame, s, point, s.grasp_height_m)


def scratch(frame: TableFrame, s: PrimitiveSettings, point: Vec3) -> PrimitiveMoves:
    """SCRATCH one layer: fingertips to the bag surface (point z), then pinch."""
    height = point[2] - frame.table_z_m + s.surface_offset_m
    return _contact_pick(Primitive.SCRATCH, frame, s, point, height)


def close(frame: TableFrame, s: PrimitiveSettings, point: Vec3) -> PrimitiveMoves:
    """CLOSE: grasp one layer at the opening (object inside), like SCRATCH."""
    height = point[2] - frame.table_z_m + s.surface_offset_m
    return _contact_pick(Primitive.CLOSE, frame, s, point, height)


def pick(frame: TableFrame, s: PrimitiveSettings, point: Vec3) -> PrimitiveMoves:
    """PICK the object: close ``pick_depth_m`` below its top, never in contact range."""
    x, y, z = point
    approach = (x, y, _approach_z(frame, s, point))
    bottom_z = max(
        z - s.pick_depth_m + frame.fingertip_drop_m, frame.free_floor_tcp_m(s)
    )
    bottom_z = min(bottom_z, approach[2])
    raise_z = max(frame.tcp_for_fingertips_m(s.transfer_height_m), approach[2])
    moves = (
        Move("approach", approach),
        Move("descend", (x, y, bottom_z), speed_factor=s.contact_speed_factor),
        Move("raise", (x, y, raise_z)),
    )
    gripper = (
        GripperStep(-1, GripperCommand.OPEN, s.gripper_open),
        GripperStep(1, GripperCommand.CLOSE, s.gripper_close),
    )
    return PrimitiveMoves(Primitive.PICK, moves, gripper, point)


def lift(
    frame: TableFrame, s: PrimitiveSettings, start_m: Vec3, lift_z_m: float
) -> PrimitiveMoves:
    """LIFT: straight up to ``lift_z_m`` (z of the D_s0 point), then open to drop."""
    height = lift_z_m - frame.table_z_m
    if not math.isfinite(lift_z_m) or height < s.min_lift_height_m:
        raise InvalidValueError(
            "lift height",
            round(height, 6),
            f"a height >= {s.min_lift_height_m} m above the table (z >= "
            f"{frame.table_z_m + s.min_lift_height_m:.4f} m)",
        )
    x, y, _ = start_m
    target = (x, y, max(lift_z_m, frame.free_floor_tcp_m(s)))
    moves = (Move("lift", target),)
    gripper = (GripperStep(0, GripperCommand.OPEN, s.gripper_open),)
    return PrimitiveMoves(Primitive.LIFT, moves, gripper, (x, y, lift_z_m))


def drag(
    frame: TableFrame, s: PrimitiveSettings, start_m: Vec3, point: Vec3
) -> PrimitiveMoves:
    """DRAG the grasped layer low over the table to ``point``, release, retreat."""
    x, y, _ = point
    low_z = max(frame.tcp_for_fingertips_m(s.drag_height_m), frame.free_floor_tcp_m(s))
    moves = (
        Move("drag", (x, y, low_z)),
        Move("retreat", (x, y, low_z + s.retreat_height_m)),
    )
    gripper = (GripperStep(0, GripperCommand.OPEN, s.gripper_open),)
    return PrimitiveMoves(Primitive.DRAG, moves, gripper, point)


def place(
    frame: TableFrame, s: PrimitiveSettings, start_m: Vec3, point: Vec3
) -> PrimitiveMoves:
    """PLACE the object above ``point``: transfer high, lower, open, retreat."""
    x, y, z = point
    transfer_z = max(
        frame.tcp_for_fingertips_m(s.transfer_height_m),
        start_m[2],
        z + s.min_approach_gap_m,
    )
    low_z = max(
        z + s.place_height_m + frame.fingertip_drop_m, frame.free_floor_tcp_m(s)
    )
    low_z = min(low_z, transfer_z)
    moves = (
        Move("transfer", (x, y, transfer_z)),
        Move("lower", (x, y, low_z), speed_factor=s.contact_speed_factor),
        Move("retreat", (x, y, low_z + s.retreat_height_m)),
    )
    gripper = (GripperStep(1, GripperCommand.OPEN, s.gripper_open),)
    return PrimitiveMoves(Primitive.PLACE, moves, gripper, point)


def carry(
    frame: TableFrame, s: PrimitiveSettings, start_m: Vec3, point: Vec3
) -> PrimitiveMoves:
    """CARRY the bag (object inside) to the carry pose ``point``; keep holding."""
    target = (point[0], point[1], max(point[2], frame.free_floor_tcp_m(s)))
    return PrimitiveMoves(Primitive.CARRY, (Move("carry", target),), (), point)


def primary_moves(
    primitive: Primitive, frame: TableFrame, s: PrimitiveSettings, point: Vec3
) -> PrimitiveMoves:
    """The moves of a primary primitive (GRASP, SCRATCH, PICK, CLOSE) at ``point``."""
    builders = {
        Primitive.GRASP: grasp,
        Primitive.SCRATCH: scratch,
        Primitive.PICK: pick,
        Primitive.CLOSE: close,
    }
    if primitive not in builders:
        raise InvalidValueError(
            "primary primitive", str(primitive), "one of grasp, scratch, pick, close"
        )
    return builders[primitive](frame, s, point)


def complementary_moves(
    primitive: Primitive,
    frame: TableFrame,
    s: PrimitiveSettings,
    start_m: Vec3,
    point: Vec3,
) -> PrimitiveMoves:
    """The moves of a complementary primitive from ``start_m``, toward ``point``.

    LIFT uses only the z of ``point`` (D_s0 points carry table z + height).
    """
    if primitive is Primitive.LIFT:
        return lift(frame, s, start_m, point[2])
    builders = {Primitive.DRAG: drag, Primitive.PLACE: place, Primitive.CARRY: carry}
    if primitive not in builders:
        raise InvalidValueError(
            "complementary primitive", str(primitive), "one of lift, drag, place, carry"
        )
    return builders[primitive](frame, s, start_m, point)
