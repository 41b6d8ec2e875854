"""The independent plan check: DESIGN.md safety invariants 1-2 on every sample.

Independent of the controller and of ``motion.model``'s fast path: the check
builds its own Pinocchio model and geometry model from the URDF
(``pin.buildModelFromUrdf`` / ``pin.buildGeomFromUrdf``), cross-checks the
URDF's sphere list against the explicit sphere data (names, radii, offsets),
and computes the forward kinematics of every collision sphere and the TCP for
all samples at once (a batched product of the URDF's joint placements and
z-rotations), verified against Pinocchio's own FK at the ends of each
segment.

Each trajectory is resampled at 1 ms (linear in q between the trajectory's
samples, which is how a position-controlled arm interpolates) and checked:

* table: every sphere's bottom (centre z - radius) stays at least
  ``table_margin_m`` above the table plane; in contact segments the fingertip
  spheres (only they) may come down to ``contact_margin_m``, and only GRASP,
  SCRATCH and CLOSE segments may be contact segments;
* joint positions inside [q_min + guard band, q_max - guard band];
* |qd| <= v_max * speed_scale and |qdd| <= a_max * accel_scale, both as given
  in the arrays and as finite differences of q (so arrays that lie about their
  derivatives fail too), within a small relative tolerance for sampling;
* the TCP inside the workspace box;
* segments chain (each starts where the previous ended) and start and end at rest.
"""

from __future__ import annotations

import dataclasses
import logging
from collections.abc import Sequence
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from motion.cell import Cell, load_cell
from motion.errors import PlanCheckError, Violation
from motion.model import SphereSpec, load_collision_spheres, load_joint_data, urdf_path
from motion.plan import Plan
from plugins.errors import ConfigError, InvalidValueError
from plugins.states import Primitive

log = logging.getLogger(__name__)

#: The only primitives whose contact segments may bring the fingertips to the
#: contact margin (DESIGN.md invariant 1).
CONTACT_PRIMITIVES = frozenset({Primitive.GRASP, Primitive.SCRATCH, Primitive.CLOSE})
#: Link whose spheres are given in the TCP frame (they follow the TCP offset).
TCP_LINK = "tcp"
#: Link the TCP is offset from, along its z axis.
FLANGE_LINK = "gripper"


@dataclass(frozen=True)
class CheckTolerances:
    """Tolerances of the check; documented in docs/primitives-and-safety.md.

    Attributes:
        resample_dt_s: Resampling step for the geometric checks (1 ms).
        velocity_rel: Relative slack on the velocity limits (sampling).
        acceleration_rel: Relative slack on the acceleration limits (the
            time-parametrization enforces limits at grid points only).
        position_rad: Absolute slack on the guarded joint limits.
        clearance_m: Absolute slack on table clearances (float rounding).
        workspace_m: Absolute slack on the workspace box.
        continuity_rad: Largest jump allowed between consecutive segments.
        rest_rad_s: Largest |qd| allowed at the start and end of a segment.
        fk_crosscheck_m: Largest difference between the batched FK and Pinocchio's.
    """

    resample_dt_s: float = 0.001
    velocity_rel: float = 0.01
    acceleration_rel: float = 0.05
    position_rad: float = 1e-9
    clearance_m: float = 1e-9
    workspace_m: float = 1e-6
    continuity_rad: float = 1e-6
    rest_rad_s: float = 1e-3
    fk_crosscheck_m: float = 1e-9


class PlanChecker:
    """The check's own kinematic model, built from a URDF and a cell."""

    def __init__(
        self,
        urdf: str | Path | None = None,
        cell: Cell | None = None,
        spheres: Sequence[SphereSpec] | None = None,
        a_max: NDArray | None = None,
        tolerances: CheckTolerances | None = None,
    ) -> None:
        self.urdf = Path(urdf) if urdf is not None else urdf_path()
        self.cell = cell if cell is not None else load_cell()
        self.tol = tolerances or CheckTolerances()
        try:
            self.model = pin.buildModelFromUrdf(str(self.urdf))
            geom = pin.buildGeomFromUrdf(self.model, str(self.urdf), pin.COLLISION)
        except (RuntimeError, ValueError, OSError) as exc:
            raise ConfigError(
                str(self.urdf), f"pinocchio cannot load it: {exc}"
            ) from None
        self.data = self.model.createData()
        m = self.model
        self.n = m.nq
        for j in m.joints[1:]:
            if j.shortname() != "JointModelRZ":
                raise ConfigError(
                    str(self.urdf), f"joint {j.shortname()}: only revolute-z joints"
                )
        self.joint_names = tuple(m.names[i] for i in range(1, m.njoints))
        self.q_min = np.array(m.lowerPositionLimit, dtype=float)
        self.q_max = np.array(m.upperPositionLimit, dtype=float)
        self.v_max = np.array(m.velocityLimit, dtype=float)
        self.a_max = (
            np.asarray(a_max, dtype=float)
            if a_max is not None
            else load_joint_data()[0]
        )
        self._placements = [
            m.jointPlacements[j].homogeneous for j in range(1, m.njoints)
        ]

        # TCP: the cell's offset along the flange z axis, in its parent joint's frame.
        flange = m.frames[m.getFrameId(FLANGE_LINK)]
        tcp_in_joint = flange.placement * pin.SE3(
            np.eye(3), np.array([0.0, 0.0, self.cell.tcp_offset_m])
        )
        self._tcp_joint = int(flange.parentJoint)
        self._tcp_local = tcp_in_joint.homogeneous

        # Spheres from pinocchio's geometry model, named and flagged from the
        # explicit data; both must agree link by link.
        explicit = (
            tuple(spheres) if spheres is not None else load_collision_spheres(self.urdf)
        )
        objects = list(geom.geometryObjects)
        if len(objects) != len(explicit):
            raise ConfigError(
                str(self.urdf),
                f"{len(objects)} collision spheres in the URDF, {len(explicit)} in the sphere data",
            )
        joints, local, radii = [], [], []
        for spec, obj in zip(explicit, objects, strict=True):
            link = m.frames[obj.parentFrame].name
            radius = float(getattr(obj.geometry, "radius", np.nan))
            if link != spec.link or abs(radius - spec.radius_m) > 1e-12:
                raise ConfigError(
                    str(self.urdf),
                    f"sphere {spec.name}: data says {spec.link} r={spec.radius_m}, "
                    f"URDF says {link} r={radius}",
                )
            frame = m.frames[obj.parentFrame]
            in_link = frame.placement.actInv(obj.placement).translation
            if np.max(np.abs(in_link - np.asarray(spec.offset_m))) > 1e-9:
                raise ConfigError(
                    str(self.urdf), f"sphere {spec.name}: offset differs from the URDF"
                )
            base = tcp_in_joint if link == TCP_LINK else frame.placement
            joints.append(int(obj.parentJoint))
            local.append(np.append(base.act(in_link), 1.0))
            radii.append(radius)
        self.sphere_names = tuple(s.name for s in explicit)
        self.sphere_is_finger = np.array([s.is_finger for s in explicit], dtype=bool)
        self.sphere_radii = np.array(radii)
        self._sphere_joint = np.array(joints)
        self._sphere_local = np.array(local)  # (S, 4) homogeneous, parent joint frame

    # -- kinematics ------------------------------------------------------------
    def joint_transforms(self, q: NDArray) -> list[NDArray]:
        """World poses of the base and the joint frames for ``q`` (N, 7).

        Returns a list of J+1 arrays of shape (4, 3, N): column c of [R | p]
        (c = 0..2 the rotation's columns, 3 the position) for all N samples,
        laid out so that every operation runs over N contiguous numbers.
        """
        q = np.atleast_2d(np.asarray(q, dtype=float))
        n = q.shape[0]
        qt = np.ascontiguousarray(q.T)
        cos, sin = np.cos(qt), np.sin(qt)
        frame = np.zeros((4, 3, n))
        frame[0, 0] = frame[1, 1] = frame[2, 2] = 1.0
        out = [frame]
        for j in range(self.n):
            place = self._placements[j]
            moved = np.empty((4, 3, n))
            for col in range(4):  # [R|p] @ placement, column by column
                acc = frame[3].copy() if col == 3 else np.zeros((3, n))
                for k in range(3):
                    if place[k, col] != 0.0:
                        acc += place[k, col] * frame[k]
                moved[col] = acc
            nxt = np.empty_like(moved)  # then the rotation about the joint's z
            nxt[0] = cos[j] * moved[0] + sin[j] * moved[1]
            nxt[1] = cos[j] * moved[1] - sin[j] * moved[0]
            nxt[2:] = moved[2:]
            out.append(nxt)
            frame = nxt
        return out

    def points(self, q: NDArray) -> tuple[NDArray, NDArray]:
        """Sphere centres (N, S, 3) and TCP positions (N, 3) for ``q`` (N, 7), metres."""
        tf = self.joint_transforms(q)

        def apply(joint: int, local: NDArray) -> NDArray:
            f = tf[joint]
            return (f[0] * local[0] + f[1] * local[1] + f[2] * local[2] + f[3]).T

        centres = np.stack(
            [
                apply(j, p)
                for j, p in zip(self._sphere_joint, self._sphere_local, strict=True)
            ],
            axis=1,
        )
        return centres, apply(self._tcp_joint, self._tcp_local[:, 3])

    def pinocchio_points(self, q: NDArray) -> tuple[NDArray, NDArray]:
        """Sphere centres (S, 3) and TCP (3,) for one q, through pinocchio's FK."""
        pin.forwardKinematics(self.model, self.data, np.asarray(q, dtype=float))
        tf = [self.data.oMi[j].homogeneous for j in range(self.model.njoints)]
        centres = np.array(
            [
                tf[j][:3, :] @ p
                for j, p in zip(self._sphere_joint, self._sphere_local, strict=True)
            ]
        )
        return centres, tf[self._tcp_joint][:3, :] @ self._tcp_local[:, 3]

    # -- checks ------------------------------------------------------------------
    def check_arrays(
        self,
        t: NDArray,
        q: NDArray,
        qd: NDArray,
        qdd: NDArray,
        contact: NDArray | bool = False,
        segment: NDArray | int = 0,
        speed_scale: float | None = None,
        accel_scale: float | None = None,
        time_offset_s: float = 0.0,
        crosscheck: Sequence[int] | None = None,
    ) -> list[Violation]:
        """Check one sampled trajectory; returns the violations (worst per kind and body).

        Args:
            t: (N,) sample times, s, strictly increasing.
            q: (N, 7) joint positions, rad.
            qd: (N, 7) joint velocities, rad/s.
            qdd: (N, 7) joint accelerations, rad/s^2.
            contact: bool or (N,) per-sample contact flags; an interval between
                two samples counts as contact only if both ends do.
            segment: int or (N,) segment index of each sample (for reports).
            speed_scale: Scaling of the velocity limits (default: the cell's).
            accel_scale: Scaling of the acceleration limits (default: the cell's).
            time_offset_s: Added to reported times.
            crosscheck: Sample indices where the batched FK is compared with
                pinocchio's (default: the first and the last).
        """
        t = np.asarray(t, dtype=float)
        arrays = [np.asarray(a, dtype=float) for a in (q, qd, qdd)]
        n = t.size
        for name, a in zip(("q", "qd", "qdd"), arrays, strict=True):
            if a.shape != (n, self.n):
                raise InvalidValueError(name, a.shape, f"shape ({n}, {self.n})")
        q, qd, qdd = arrays
        if n < 1 or (n > 1 and np.any(np.diff(t) <= 0)):
            raise InvalidValueError(
                "t", "not strictly increasing", "increasing sample times"
            )
        scale_v = self.cell.speed_scale if speed_scale is None else float(speed_scale)
        scale_a = self.cell.accel_scale if accel_scale is None else float(accel_scale)
        for name, s in (("speed_scale", scale_v), ("accel_scale", scale_a)):
            if not (np.isfinite(s) and 0.0 < s <= 1.0):
                raise InvalidValueError(name, s, "a fraction in (0, 1]")
        contact_k = np.broadcast_to(np.asarray(contact, dtype=bool), (n,))
        seg_k = np.broadcast_to(np.asarray(segment, dtype=int), (n,))
        out: list[Violation] = []
        if not (
            np.all(np.isfinite(q))
            and np.all(np.isfinite(qd))
            and np.all(np.isfinite(qdd))
        ):
            k = int(np.argmax(~np.all(np.isfinite(np.hstack([q, qd, qdd])), axis=1)))
            return [
                Violation(
                    "non_finite",
                    int(seg_k[k]),
                    t[k] + time_offset_s,
                    np.nan,
                    0.0,
                    "arrays",
                )
            ]

        # Joint positions inside the guarded limits (linear interpolation keeps
        # the extremes at the samples).
        lo = self.q_min + self.cell.guard_band_rad
        hi = self.q_max - self.cell.guard_band_rad
        for j, name in enumerate(self.joint_names):
            self._worst(
                out,
                "joint_position_low",
                name,
                lo[j] - q[:, j],
                self.tol.position_rad,
                q[:, j],
                lo[j],
                t,
                seg_k,
                time_offset_s,
            )
            self._worst(
                out,
                "joint_position_high",
                name,
                q[:, j] - hi[j],
                self.tol.position_rad,
                q[:, j],
                hi[j],
                t,
                seg_k,
                time_offset_s,
            )
        # Velocities and accelerations, as given and as finite differences.
        v_lim = self.v_max * scale_v
        a_lim = self.a_max * scale_a
        for j, name in enumerate(self.joint_names):
            vl, al = (
                v_lim[j] * (1 + self.tol.velocity_rel),
                a_lim[j] * (1 + self.tol.acceleration_rel),
            )
            self._worst(
                out,
                "joint_velocity",
                name,
                np.abs(qd[:, j]) - vl,
                0.0,
                np.abs(qd[:, j]),
                v_lim[j],
                t,
                seg_k,
                time_offset_s,
            )
            self._worst(
                out,
                "joint_acceleration",
                name,
                np.abs(qdd[:, j]) - al,
                0.0,
                np.abs(qdd[:, j]),
                a_lim[j],
                t,
                seg_k,
                time_offset_s,
            )
        if n >= 2:
            dt = np.diff(t)
            vel = np.diff(q, axis=0) / dt[:, None]
            for j, name in enumerate(self.joint_names):
                vl = v_lim[j] * (1 + self.tol.velocity_rel)
                self._worst(
                    out,
                    "fd_velocity",
                    name,
                    np.abs(vel[:, j]) - vl,
                    0.0,
                    np.abs(vel[:, j]),
                    v_lim[j],
                    t[1:],
                    seg_k[1:],
                    time_offset_s,
                )
        if n >= 3:
            acc = 2.0 * np.diff(vel, axis=0) / (dt[1:] + dt[:-1])[:, None]
            for j, name in enumerate(self.joint_names):
                al = a_lim[j] * (1 + self.tol.acceleration_rel)
                self._worst(
                    out,
                    "fd_acceleration",
                    name,
                    np.abs(acc[:, j]) - al,
                    0.0,
                    np.abs(acc[:, j]),
                    a_lim[j],
                    t[1:-1],
                    seg_k[1:-1],
                    time_offset_s,
                )

        # Geometry at 1 ms: resample linearly between the samples.
        tf, qf, cf, sf = self._resample(t, q, contact_k, seg_k)
        centres, tcp = self.points(qf)
        table = self.cell.table_z_m
        bottom = centres[:, :, 2] - self.sphere_radii[None, :] - table  # (M, S)
        margin = np.where(
            cf[:, None] & self.sphere_is_finger[None, :],
            self.cell.contact_margin_m,
            self.cell.table_margin_m,
        )
        for s, name in enumerate(self.sphere_names):
            kind = (
                "fingertip_clearance" if self.sphere_is_finger[s] else "table_clearance"
            )
            self._worst(
                out,
                kind,
                name,
                margin[:, s] - bottom[:, s],
                self.tol.clearance_m,
                bottom[:, s],
                margin[:, s],
                tf,
                sf,
                time_offset_s,
            )
        box_lo = np.asarray(self.cell.workspace_min_m)
        box_hi = np.asarray(self.cell.workspace_max_m)
        for a, axis in enumerate("xyz"):
            self._worst(
                out,
                "workspace_low",
                f"tcp {axis}",
                box_lo[a] - tcp[:, a],
                self.tol.workspace_m,
                tcp[:, a],
                box_lo[a],
                tf,
                sf,
                time_offset_s,
            )
            self._worst(
                out,
                "workspace_high",
                f"tcp {axis}",
                tcp[:, a] - box_hi[a],
                self.tol.workspace_m,
                tcp[:, a],
                box_hi[a],
                tf,
                sf,
                time_offset_s,
            )

        # The batched FK must agree with pinocchio's.
        idx = sorted({0, n - 1} if crosscheck is None else {int(i) for i in crosscheck})
        batched_c, batched_t = self.points(q[idx])
        for row, k in enumerate(idx):
            pc, pt = self.pinocchio_points(q[k])
            err = max(
                np.max(np.abs(pc - batched_c[row])), np.max(np.abs(pt - batched_t[row]))
            )
            if err > self.tol.fk_crosscheck_m:
                out.append(
                    Violation(
                        "fk_mismatch",
                        int(seg_k[k]),
                        t[k] + time_offset_s,
                        err,
                        self.tol.fk_crosscheck_m,
                        "batched FK",
                    )
                )
        return out

    def _resample(
        self, t: NDArray, q: NDArray, contact: NDArray, seg: NDArray
    ) -> tuple[NDArray, NDArray, NDArray, NDArray]:
        """Times (M,), q (M, 7), contact (M,), segment (M,) at <= 1 ms spacing."""
        if t.size == 1:
            return t, q, contact, seg
        dt = self.tol.resample_dt_s
        steps = np.maximum(np.ceil(np.diff(t) / dt).astype(int), 1)
        # interval k contributes samples at fractions 0, 1/steps, ... (1 excluded)
        idx = np.repeat(np.arange(t.size - 1), steps)
        start = np.cumsum(steps) - steps
        frac = (np.arange(idx.size) - np.repeat(start, steps)) / np.repeat(steps, steps)
        tf = np.append(t[idx] + frac * (t[idx + 1] - t[idx]), t[-1])
        qf = np.vstack([q[idx] + frac[:, None] * (q[idx + 1] - q[idx]), q[-1:]])
        cf = np.append(contact[idx] & contact[idx + 1], contact[-1])
        sf = np.append(seg[idx + 1], seg[-1])
        return tf, qf, cf, sf

    @staticmethod
    def _worst(
        out: list[Violation],
        kind: str,
        where: str,
        excess: NDArray,
        tol: float,
        value: NDArray,
        limit: NDArray | float,
        t: NDArray,
        seg: NDArray,
        offset: float,
    ) -> None:
        """Append one Violation per segment where ``excess`` > ``tol`` (at its worst)."""
        bad = excess > tol
        if not np.any(bad):
            return
        limit_arr = np.broadcast_to(np.asarray(limit, dtype=float), excess.shape)
        for s in np.unique(seg[bad]):
            sel = np.flatnonzero(bad & (seg == s))
            k = sel[np.argmax(excess[sel])]
            out.append(
                Violation(
                    kind,
                    int(s),
                    float(t[k] + offset),
                    float(value[k]),
                    float(limit_arr[k]),
                    where,
                )
            )

    def check_plan(
        self,
        plan: Plan,
        speed_scale: float | None = None,
        accel_scale: float | None = None,
        start_q: NDArray | None = None,
    ) -> list[Violation]:
        """Every violation of every segment of ``plan``, plus chaining and rest."""
        out: list[Violation] = []
        if not plan.segments:
            return [Violation("empty_plan", -1, 0.0, 0.0, 1.0, "plan")]
        for e in plan.gripper_events:
            if not -1 <= e.after_segment < len(plan.segments):
                out.append(
                    Violation(
                        "gripper_event",
                        e.after_segment,
                        0.0,
                        e.after_segment,
                        len(plan.segments) - 1,
                        f"{e.command.value} event",
                    )
                )
        offset = 0.0
        prev_end = None if start_q is None else np.asarray(start_q, dtype=float)
        for k, seg in enumerate(plan.segments):
            tr = seg.trajectory
            if seg.contact and Primitive.parse(seg.primitive) not in CONTACT_PRIMITIVES:
                # the fingertips' contact margin is for these primitives only
                out.append(
                    Violation(
                        "contact_exception",
                        k,
                        offset,
                        1.0,
                        0.0,
                        f"{Primitive.parse(seg.primitive).value}.{seg.name}",
                    )
                )
            if prev_end is not None:
                jump = float(np.max(np.abs(tr.q[0] - prev_end)))
                if jump > self.tol.continuity_rad:
                    where = (
                        "plan start"
                        if k == 0
                        else f"{plan.segments[k - 1].name} -> {seg.name}"
                    )
                    out.append(
                        Violation(
                            "continuity",
                            k,
                            offset,
                            jump,
                            self.tol.continuity_rad,
                            where,
                        )
                    )
            for end, pos in (("start", 0), ("end", -1)):
                speed = float(np.max(np.abs(tr.qd[pos])))
                if speed > self.tol.rest_rad_s:
                    out.append(
                        Violation(
                            "not_at_rest",
                            k,
                            offset + tr.t[pos] - tr.t[0],
                            speed,
                            self.tol.rest_rad_s,
                            f"{seg.name} {end}",
                        )
                    )
            offset += tr.duration
            prev_end = tr.q[-1]
        # one pass over the whole plan on one clock (cheaper than per segment)
        arrays, ends = _concatenate(plan)
        out += self.check_arrays(
            arrays["t"],
            arrays["q"],
            arrays["qd"],
            arrays["qdd"],
            arrays["contact"],
            arrays["segment"],
            speed_scale,
            accel_scale,
            crosscheck=[0, *ends],
        )
        return out


@lru_cache(maxsize=8)
def _cached_checker(urdf: str, cell: Cell) -> PlanChecker:
    return PlanChecker(urdf, cell)


def checker_for(model_or_urdf: Any = None, cell: Cell | None = None) -> PlanChecker:
    """A (cached) checker for a RobotModel, a URDF path or the bundled URDF.

    A RobotModel contributes only its cell and its URDF path (``urdf_path``
    attribute if it has one); the kinematics are rebuilt from the URDF.
    """
    urdf: Any = model_or_urdf
    if model_or_urdf is not None and not isinstance(model_or_urdf, str | Path):
        if cell is None:
            cell = getattr(model_or_urdf, "cell", None)
        urdf = getattr(model_or_urdf, "urdf_path", None)
        if callable(urdf):
            urdf = urdf()
    path = str(urdf) if urdf is not None else str(urdf_path())
    return _cached_checker(path, cell if cell is not None else load_cell())


def check_plan(
    plan: Plan,
    model_or_urdf: Any = None,
    cell: Cell | None = None,
    speed_scale: float | None = None,
    start_q: NDArray | None = None,
) -> list[Violation]:
    """The violations of ``plan`` (empty: safe) under the cell's invariants."""
    return checker_for(model_or_urdf, cell).check_plan(
        plan, speed_scale, start_q=start_q
    )


def assert_plan_safe(
    plan: Plan,
    model_or_urdf: Any = None,
    cell: Cell | None = None,
    speed_scale: float | None = None,
    start_q: NDArray | None = None,
) -> None:
    """Raise PlanCheckError listing the violations, if there are any."""
    violations = check_plan(plan, model_or_urdf, cell, speed_scale, start_q)
    if violations:
        log.warning("plan check failed: %s", violations[:3])
        raise PlanCheckError(violations)


def mark_passed(plan: Plan) -> Plan:
    """``plan`` marked as passed and bound to its arrays (call only after a pass)."""
    return dataclasses.replace(plan, checked=True, check_digest=plan.digest())


def certify(
    plan: Plan,
    model_or_urdf: Any = None,
    cell: Cell | None = None,
    speed_scale: float | None = None,
    start_q: NDArray | None = None,
) -> Plan:
    """Check ``plan`` (PlanCheckError on any violation) and return it certified."""
    assert_plan_safe(plan, model_or_urdf, cell, speed_scale, start_q)
    return mark_passed(plan)


def refusal(plan: Plan) -> str:
    """Why a driver must refuse ``plan`` ("" when it is certified)."""
    if not plan.checked:
        return "checked flag not set"
    if plan.check_digest != plan.digest():
        return "its arrays or events differ from the ones that passed the check"
    return ""


def check_arrays(
    t: NDArray,
    q: NDArray,
    qd: NDArray,
    qdd: NDArray,
    urdf: str | Path | None = None,
    cell: Cell | None = None,
    contact: NDArray | bool = False,
    segment: NDArray | int = 0,
    speed_scale: float | None = None,
) -> list[Violation]:
    """Re-check exported arrays (t, q, qd, qdd) from the URDF alone.

    ``contact`` (N,) marks contact samples (as exported); without it every
    sample is held to the free-motion margins, which is stricter.
    """
    return checker_for(urdf, cell).check_arrays(
        t, q, qd, qdd, contact=contact, segment=segment, speed_scale=speed_scale
    )


def _concatenate(plan: Plan) -> tuple[dict[str, NDArray], list[int]]:
    """The segments on one clock, and the index of each segment's last sample.

    A later segment's first sample, equal to the previous one's last, is dropped.
    """
    parts: dict[str, list[NDArray]] = {
        k: [] for k in ("t", "q", "qd", "qdd", "contact", "segment")
    }
    offset = 0.0
    ends: list[int] = []
    count = 0
    for k, seg in enumerate(plan.segments):
        tr = seg.trajectory
        sl = slice(1, None) if k > 0 else slice(None)
        t = tr.t[sl] - tr.t[0] + offset
        parts["t"].append(t)
        for name in ("q", "qd", "qdd"):
            parts[name].append(getattr(tr, name)[sl])
        parts["contact"].append(np.full(t.size, bool(seg.contact)))
        parts["segment"].append(np.full(t.size, k, dtype=int))
        count += t.size
        ends.append(count - 1)
        offset += tr.duration
    return {k: np.concatenate(v) for k, v in parts.items()}, ends


def plan_arrays(plan: Plan, checker: PlanChecker | None = None) -> dict[str, NDArray]:
    """A plan as one sampled trajectory, the format ``check_arrays`` re-checks.

    Segments are concatenated on one clock (a later segment's first sample,
    equal to the previous one's last, is dropped). Keys: ``t`` (N,) s, ``q``,
    ``qd``, ``qdd`` (N, 7), ``tcp`` (N, 3) m base frame, ``contact`` (N,) bool,
    ``segment`` (N,) int.
    """
    checker = checker if checker is not None else checker_for()
    out, _ = _concatenate(plan)
    out["tcp"] = checker.points(out["q"])[1]
    return out
