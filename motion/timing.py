"""Time a joint path with TOPP-RA under scaled velocity and acceleration limits.

The geometric path is a cubic spline ("not-a-knot" ends) through the joint
waypoints, parametrised by cumulative joint-space distance; the trajectory
starts and ends at rest (path speed 0 at both ends). A "clamped" spline
(zero dq/ds at the ends) is avoided on purpose: TOPP-RA's grid then sees zero
speed at the last two grid points and the duration blows up. TOPP-RA (``toppra``) finds the time-optimal path speed under
``|qd| <= v_max * joint_velocity_scale`` and ``|qdd| <= a_max * accel_scale``; the
path speeds at its grid points (toppra's public ``problem_data``) become a
constant-acceleration profile, :class:`PathSpeed` (toppra's
``ParametrizeConstAccel`` formula, vectorised here; the spline parametrizer
overshoots acceleration limits), which is sampled at the driver rate into a
:class:`motion.trajectory.Trajectory`.

TOPP-RA enforces the limits at its grid points only; between them velocity
and acceleration can creep above (a few percent on short paths). The limits
handed to TOPP-RA are therefore ``LIMIT_MARGIN`` (97 %) of the scaled limits,
the result is checked at every sample and midway between samples, and if it
still creeps over 100 % the whole profile is slowed down uniformly (path speed
times k, so joint velocities times k and accelerations times k^2) until both
peaks sit at ``RETIGHTEN_TARGET`` (99 %), at most ``MAX_RETIGHTEN`` times; a
slowed profile is TOPP-RA's own, run once. Sampled values stay within the
scaled limits (tests allow 1e-6 relative). The spline, TOPP-RA's grid (every
waypoint and the midpoint between each two) and the profile live in
``motion.path_profile``.
"""

from __future__ import annotations

import logging
import math
import numbers

import numpy as np
import toppra
from numpy.typing import NDArray

from motion.cell import Cell
from motion.errors import MotionError
from motion.model import RobotModel
from motion.path_profile import (
    JointSpline,
    PathSpeed,
    ProfileError,
    densify,
    evaluate,
    grid_for,
    refined,
    toppra_profile,
)
from motion.trajectory import Trajectory
from plugins.errors import InvalidValueError

log = logging.getLogger(__name__)
toppra.setup_logging("WARNING")
logging.getLogger("toppra").setLevel(logging.WARNING)

#: Fraction of the scaled limits handed to TOPP-RA (room for between-grid creep).
LIMIT_MARGIN = 0.97
#: Waypoints closer than this (joint-space norm, rad) are merged.
MIN_STEP_RAD = 1e-6
#: Slow-downs of the profile if the dense check finds creep, and the peak they aim at.
MAX_RETIGHTEN = 4
RETIGHTEN_TARGET = 0.99
#: Grid refinements (doubling) if TOPP-RA leaves a zero speed inside the path.
MAX_REFINE = 3
#: A grid segment whose end speeds sum to less than this fraction of the peak stalls.
STALL_FRACTION = 1e-3


class TimingError(MotionError):
    """TOPP-RA found no feasible time parametrisation of a path."""

    def __init__(self, reason: str) -> None:
        self.reason = reason
        super().__init__(f"path timing failed: {reason}")


def check_scale(name: str, value: object) -> float:
    """``value`` as a speed or acceleration scaling in (0, 1], or InvalidValueError naming ``name``.

    Internal scalings (a contact move's share of the cell's, a re-timing's)
    may lie below the floor a user's scale is held to (``motion.cell.MIN_SCALE``).

    The one check of a limit scaling: the planner's ``joint_velocity_scale`` and
    ``time_path``'s ``joint_velocity_scale`` / ``accel_scale`` go through it.
    """
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise InvalidValueError(name, value, "a number in (0, 1]")
    v = float(value)
    if not math.isfinite(v) or not 0.0 < v <= 1.0:
        raise InvalidValueError(name, value, "a fraction in (0, 1] (> 0)")
    return v


def _profile(
    path: JointSpline, grid: NDArray, v_lim: NDArray, a_lim: NDArray
) -> PathSpeed:
    """TOPP-RA's profile on ``grid``, refined while a path speed stalls inside the path."""
    for _refine in range(MAX_REFINE + 1):
        try:
            profile = toppra_profile(path, grid, v_lim, a_lim)
        except ProfileError as exc:
            raise TimingError(
                f"TOPP-RA found the path infeasible under the scaled limits ({exc.code})"
            ) from None
        # a coarse grid can leave a (near) zero path speed at the grid point
        # before the end, so one constant-acceleration segment starts and ends
        # at rest and takes "forever". A finer grid removes it.
        vel = profile.speed
        if float(np.min(vel[1:] + vel[:-1])) > STALL_FRACTION * float(vel.max()):
            return profile
        grid = refined(grid)
        log.debug("zero interior path speed; refining the grid to %d points", grid.size)
    raise TimingError("TOPP-RA stalls inside the path even on a fine grid")


def time_path(
    q_path: NDArray,
    model: RobotModel,
    cell: Cell | None = None,
    joint_velocity_scale: float | None = None,
    rate_hz: float | None = None,
    accel_scale: float | None = None,
) -> Trajectory:
    """A timed trajectory along the joint path ``q_path`` (M, 7) rad, at rest at both ends.

    Args:
        q_path: Waypoints, radians; consecutive duplicates are merged.
        model: Robot model (limits).
        cell: Cell (default speed / acceleration scaling, driver rate); the model's if None.
        joint_velocity_scale: Fraction of the velocity limits, (0, 1]; the cell's if None.
        rate_hz: Sampling rate, Hz; the cell's driver rate if None.
        accel_scale: Fraction of the acceleration limits, (0, 1]; the cell's if None.

    Returns:
        A Trajectory sampled at ``rate_hz`` from t = 0 to its duration (the last
        sample sits exactly at the end). A path that does not move gives a
        single-sample trajectory of duration 0.

    Raises:
        InvalidValueError: Bad shapes, non-finite values, zero or negative scaling or rate.
        TimingError: TOPP-RA failed.
    """
    cell = cell if cell is not None else model.cell
    vs = check_scale(
        "joint_velocity_scale",
        cell.joint_velocity_scale
        if joint_velocity_scale is None
        else joint_velocity_scale,
    )
    acs = check_scale(
        "accel_scale", cell.accel_scale if accel_scale is None else accel_scale
    )
    rate = float(cell.driver_rate_hz if rate_hz is None else rate_hz)
    if not math.isfinite(rate) or rate <= 0.0:
        raise InvalidValueError("rate_hz", rate_hz, "a positive rate in Hz")
    qs = np.asarray(q_path, dtype=float)
    if qs.ndim != 2 or qs.shape[1] != model.n_joints or qs.shape[0] < 1:
        raise InvalidValueError(
            "q_path", qs.shape, f"an (M, {model.n_joints}) array, M >= 1"
        )
    if not np.all(np.isfinite(qs)):
        raise InvalidValueError("q_path", "non-finite", "finite joint positions")

    steps = np.linalg.norm(np.diff(qs, axis=0), axis=1)
    keep = np.concatenate([[True], steps > MIN_STEP_RAD])
    qs = qs[keep]
    if qs.shape[0] < 2:
        z = np.zeros((1, model.n_joints))
        return Trajectory(np.zeros(1), qs[:1].copy(), z, z.copy())
    ss = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(qs, axis=0), axis=1))])
    if qs.shape[0] < 4:
        # densify short paths linearly: scipy's cubic spline solves 3 knots with a
        # dense LAPACK call that costs milliseconds here
        qs, ss = densify(qs, ss)
    path = JointSpline(ss, qs)
    v_cap = vs * model.v_max
    a_cap = acs * model.a_max
    profile = _profile(path, grid_for(ss), LIMIT_MARGIN * v_cap, LIMIT_MARGIN * a_cap)
    dt = 1.0 / rate
    for _attempt in range(MAX_RETIGHTEN + 1):
        duration = float(profile.duration)
        if not math.isfinite(duration) or duration <= 0.0:
            raise TimingError(f"non-positive duration {duration}")
        n = math.floor(duration / dt + 1e-9)
        t = np.arange(n + 1) * dt
        if duration - t[-1] > 1e-9:
            t = np.append(t, duration)
        else:
            t[-1] = duration
        # the limits hold at TOPP-RA's grid points: check between samples too
        # (midpoints), evaluating once per derivative order
        t_all = np.empty(2 * t.size - 1)
        t_all[0::2] = t
        t_all[1::2] = 0.5 * (t[1:] + t[:-1])
        q_all, qd_all, qdd_all = evaluate(profile, path, t_all)
        v_ratio = float((np.abs(qd_all) / v_cap).max())
        a_ratio = float((np.abs(qdd_all) / a_cap).max())
        if v_ratio <= 1.0 and a_ratio <= 1.0:
            break
        # slow the whole profile down: velocities scale by k, accelerations by
        # k^2, so k brings both peaks to 99 % (no second TOPP-RA run)
        k = min(RETIGHTEN_TARGET / v_ratio, math.sqrt(RETIGHTEN_TARGET / a_ratio), 1.0)
        profile = profile.scaled(k)
        log.debug(
            "timing creeps to %.4f (qd) / %.4f (qdd) of the limits; slowing by %.4f",
            v_ratio,
            a_ratio,
            k,
        )
    else:
        raise TimingError(
            f"sampled limits exceeded by {max(v_ratio, a_ratio) - 1.0:.2%} after "
            "slowing down"
        )
    q = q_all[0::2].copy()
    qd = qd_all[0::2].copy()
    qdd = qdd_all[0::2].copy()
    # the path is exact at its ends; pin them so endpoints match the waypoints bit for bit
    q[0], q[-1] = qs[0], qs[-1]
    qd[0] = qd[-1] = 0.0
    log.debug("timed %d waypoints: %.3f s, %d samples", len(qs), duration, len(t))
    return Trajectory(t, q, qd, qdd)
