"""Time a joint path with TOPP-RA under scaled velocity and acceleration limits.

The geometric path is a cubic spline ("not-a-knot" ends) through the joint
waypoints, parametrised by cumulative joint-space distance; the trajectory
starts and ends at rest (path speed 0 at both ends). A "clamped" spline
(zero dq/ds at the ends) is avoided on purpose: TOPP-RA's grid then sees zero
speed at the last two grid points and the duration blows up. TOPP-RA (``toppra``) finds the time-optimal path speed under
``|qd| <= v_max * speed_scale`` and ``|qdd| <= a_max * accel_scale``; the
``ParametrizeConstAccel`` parametrizer turns it into a trajectory (the spline
parametrizer overshoots acceleration limits), which is sampled at the driver
rate into a :class:`motion.trajectory.Trajectory`.

TOPP-RA enforces the limits at its grid points only; between them velocity
and acceleration can creep above (a few percent on short paths). The limits
handed to TOPP-RA are therefore ``LIMIT_MARGIN`` (97 %) of the scaled limits,
the result is checked at every sample and midway between samples, and if it still creeps over 100 %
TOPP-RA runs again with limits tightened by the excess (at most
``MAX_RETIGHTEN`` times). Sampled values stay within the scaled limits (tests
allow 1e-6 relative).
"""

from __future__ import annotations

import functools
import logging
import math

import numpy as np
import toppra
import toppra.algorithm
import toppra.constraint
from numpy.typing import NDArray

from motion.cell import Cell
from motion.errors import MotionError
from motion.model import RobotModel
from motion.trajectory import Trajectory
from plugins.errors import InvalidValueError

log = logging.getLogger(__name__)
toppra.setup_logging("WARNING")
logging.getLogger("toppra").setLevel(logging.WARNING)

#: Fraction of the scaled limits handed to TOPP-RA (room for between-grid creep).
LIMIT_MARGIN = 0.97
#: Waypoints closer than this (joint-space norm, rad) are merged.
MIN_STEP_RAD = 1e-6
#: TOPP-RA grid: this many grid points per waypoint interval, within the bounds below.
GRID_PER_INTERVAL = 2
MIN_GRIDPOINTS, MAX_GRIDPOINTS = 20, 120
#: Re-runs of TOPP-RA with tighter limits if the dense check finds creep.
MAX_RETIGHTEN = 4


class TimingError(MotionError):
    """TOPP-RA found no feasible time parametrisation of a path."""

    def __init__(self, reason: str) -> None:
        self.reason = reason
        super().__init__(f"path timing failed: {reason}")


def _check_scale(name: str, value: float) -> float:
    v = float(value)
    if not math.isfinite(v) or not 0.0 < v <= 1.0:
        raise InvalidValueError(name, value, "a fraction in (0, 1]")
    return v


@functools.lru_cache(maxsize=64)
def _constraints(v_lim: tuple[float, ...], a_lim: tuple[float, ...]) -> tuple:
    # cached: toppra's constructors format their arrays eagerly (~1 ms a call)
    v, a = np.array(v_lim), np.array(a_lim)
    return (
        toppra.constraint.JointVelocityConstraint(np.column_stack([-v, v])),
        toppra.constraint.JointAccelerationConstraint(np.column_stack([-a, a])),
    )


def _toppra(
    path: toppra.SplineInterpolator, grid: NDArray, v_lim: NDArray, a_lim: NDArray
):
    constraints = list(_constraints(tuple(v_lim.tolist()), tuple(a_lim.tolist())))
    algo = toppra.algorithm.TOPPRA(
        constraints, path, gridpoints=grid, parametrizer="ParametrizeConstAccel"
    )
    traj = algo.compute_trajectory(0.0, 0.0)
    if traj is None:
        raise TimingError("TOPP-RA found the path infeasible under the scaled limits")
    return traj


def time_path(
    q_path: NDArray,
    model: RobotModel,
    cell: Cell | None = None,
    speed_scale: float | None = None,
    rate_hz: float | None = None,
    accel_scale: float | None = None,
) -> Trajectory:
    """A timed trajectory along the joint path ``q_path`` (M, 7) rad, at rest at both ends.

    Args:
        q_path: Waypoints, radians; consecutive duplicates are merged.
        model: Robot model (limits).
        cell: Cell (default speed / acceleration scaling, driver rate); the model's if None.
        speed_scale: Fraction of the velocity limits, (0, 1]; the cell's if None.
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
    vs = _check_scale(
        "speed_scale", cell.speed_scale if speed_scale is None else speed_scale
    )
    acs = _check_scale(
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
    if (
        qs.shape[0] == 2
    ):  # a straight joint move: add a midpoint so the spline is defined
        qs = np.vstack([qs[0], 0.5 * (qs[0] + qs[1]), qs[1]])
        ss = np.array([0.0, 0.5 * ss[1], ss[1]])
    path = toppra.SplineInterpolator(ss, qs, bc_type="not-a-knot")
    v_cap = vs * model.v_max
    a_cap = acs * model.a_max
    n_grid = int(
        np.clip(GRID_PER_INTERVAL * (len(ss) - 1) + 1, MIN_GRIDPOINTS, MAX_GRIDPOINTS)
    )
    grid = np.linspace(0.0, ss[-1], n_grid)
    margin = LIMIT_MARGIN
    dt = 1.0 / rate
    for _attempt in range(MAX_RETIGHTEN + 1):
        traj = _toppra(path, grid, margin * v_cap, margin * a_cap)
        duration = float(traj.duration)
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
        qd_all = np.asarray(traj(t_all, 1))
        qdd_all = np.asarray(traj(t_all, 2))
        ratio = max(
            float((np.abs(qd_all) / v_cap).max()),
            float((np.abs(qdd_all) / a_cap).max()),
        )
        if ratio <= 1.0:
            break
        margin *= 0.99 / ratio
        log.debug(
            "timing creeps to %.4f of the limits; retightening to %.4f", ratio, margin
        )
    else:
        raise TimingError(
            f"sampled limits exceeded by {ratio - 1.0:.2%} after retightening"
        )
    q = np.asarray(traj(t))
    qd = qd_all[0::2].copy()
    qdd = qdd_all[0::2].copy()
    # the path is exact at its ends; pin them so endpoints match the waypoints bit for bit
    q[0], q[-1] = qs[0], qs[-1]
    qd[0] = qd[-1] = 0.0
    log.debug("timed %d waypoints: %.3f s, %d samples", len(qs), duration, len(t))
    return Trajectory(t, q, qd, qdd)
