"""TOPP-RA timing: limits respected after sampling, endpoints, bad scaling."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from motion.cell import Cell
from motion.model import RobotModel
from motion.timing import time_path
from plugins.errors import InvalidValueError

#: Sampled |qd|, |qdd| may exceed the scaled limits by this relative amount at most
#: (TOPP-RA runs at 97 % of them; see motion/timing.py).
REL_TOL = 1e-6


@pytest.fixture(scope="module")
def robot() -> RobotModel:
    return RobotModel.load()


def _wavy_path(robot: RobotModel, seed: int, m: int, span: float) -> np.ndarray:
    rng = np.random.default_rng(seed)
    q0 = robot.home_q
    q1 = np.clip(q0 + rng.uniform(-span, span, 7), robot.q_min + 0.1, robot.q_max - 0.1)
    s = np.linspace(0.0, 1.0, m)[:, None]
    bend = 0.05 * np.sin(np.pi * s) * rng.uniform(-1, 1, 7)
    return q0 + s * (q1 - q0) + bend


def _assert_within(robot: RobotModel, traj, vs: float, acs: float) -> None:
    assert np.all(np.abs(traj.qd) <= vs * robot.v_max * (1 + REL_TOL))
    assert np.all(np.abs(traj.qdd) <= acs * robot.a_max * (1 + REL_TOL))


@pytest.mark.parametrize("joint_velocity_scale", [0.1, 0.5, 1.0])
def test_limits_hold_after_sampling(
    robot: RobotModel, joint_velocity_scale: float
) -> None:
    """Sampled qd and qdd stay within the scaled limits; duration positive; endpoints exact."""
    qs = _wavy_path(robot, 1, 15, 0.8)
    traj = time_path(qs, robot, joint_velocity_scale=joint_velocity_scale)
    _assert_within(robot, traj, joint_velocity_scale, robot.cell.accel_scale)
    assert traj.duration > 0
    assert traj.q[0] == pytest.approx(qs[0], abs=1e-12)
    assert traj.q[-1] == pytest.approx(qs[-1], abs=1e-12)
    assert np.abs(traj.qd[0]).max() == 0.0 and np.abs(traj.qd[-1]).max() == 0.0


@settings(max_examples=25, deadline=None)
@given(
    seed=st.integers(0, 10_000),
    m=st.integers(2, 40),
    span=st.floats(0.01, 1.5),
    vs=st.floats(0.05, 1.0),
    acs=st.floats(0.05, 1.0),
)
def test_limits_hold_for_random_paths(
    robot: RobotModel, seed, m, span, vs, acs
) -> None:
    """Any path, any scaling: sampled velocities and accelerations within the scaled limits."""
    qs = _wavy_path(robot, seed, m, span)
    traj = time_path(qs, robot, joint_velocity_scale=vs, accel_scale=acs)
    _assert_within(robot, traj, vs, acs)
    assert traj.q[-1] == pytest.approx(qs[-1], abs=1e-12)


def test_sampled_at_driver_rate(robot: RobotModel) -> None:
    """Samples are 1 / rate apart (the last one lands on the end), the cell's rate by default."""
    qs = _wavy_path(robot, 2, 10, 0.5)
    traj = time_path(qs, robot)
    dt = np.diff(traj.t)
    assert dt[:-1] == pytest.approx(1.0 / robot.cell.driver_rate_hz)
    assert 0 < dt[-1] <= 1.0 / robot.cell.driver_rate_hz + 1e-12
    fast = time_path(qs, robot, rate_hz=500.0)
    assert np.diff(fast.t)[:-1] == pytest.approx(0.002)
    assert fast.duration == pytest.approx(traj.duration, rel=1e-9)


def test_slower_scale_takes_longer(robot: RobotModel) -> None:
    """Halving the speed scale makes the motion take longer."""
    qs = _wavy_path(robot, 3, 12, 0.7)
    assert (
        time_path(qs, robot, joint_velocity_scale=0.25).duration
        > time_path(qs, robot, joint_velocity_scale=0.5).duration
    )


@pytest.mark.parametrize("scale", [0.0, -0.5, 1.5, float("nan")])
def test_bad_joint_velocity_scale(robot: RobotModel, scale: float) -> None:
    """Zero, negative, > 1 or NaN speed scaling raises InvalidValueError naming it."""
    with pytest.raises(InvalidValueError, match="joint_velocity_scale"):
        time_path(_wavy_path(robot, 4, 5, 0.3), robot, joint_velocity_scale=scale)


def test_bad_paths(robot: RobotModel) -> None:
    """NaN paths, wrong shapes and bad rates raise InvalidValueError."""
    qs = _wavy_path(robot, 5, 5, 0.3)
    bad = qs.copy()
    bad[2, 3] = np.nan
    with pytest.raises(InvalidValueError):
        time_path(bad, robot)
    with pytest.raises(InvalidValueError):
        time_path(qs[:, :6], robot)
    with pytest.raises(InvalidValueError):
        time_path(qs, robot, rate_hz=0.0)


def test_still_path_is_one_sample(robot: RobotModel) -> None:
    """A path that does not move gives a single sample at rest."""
    traj = time_path(np.tile(robot.home_q, (4, 1)), robot)
    assert traj.t.shape == (1,) and traj.duration == 0.0
    assert traj.q[0] == pytest.approx(robot.home_q)


def test_cell_scaling_used_by_default(robot: RobotModel) -> None:
    """Without arguments, the cell's speed and acceleration scaling apply."""
    qs = _wavy_path(robot, 6, 10, 0.6)
    slow_cell = Cell(joint_velocity_scale=0.2, accel_scale=0.2)
    traj = time_path(qs, robot, slow_cell)
    _assert_within(robot, traj, 0.2, 0.2)
    assert traj.duration > time_path(qs, robot).duration


def test_vectorised_evaluation_matches_toppra(robot: RobotModel) -> None:
    """Our profile from toppra's public data equals toppra's own ParametrizeConstAccel.

    motion.timing reads only toppra's public ``problem_data``; this fails loudly
    if a toppra release changes what it holds or what the parametrisation means.
    """
    import toppra
    import toppra.algorithm
    import toppra.constraint

    from motion.path_profile import PathSpeed, evaluate, toppra_profile

    qs = _wavy_path(robot, 7, 12, 0.5)
    ss = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(qs, axis=0), axis=1))])
    path = toppra.SplineInterpolator(ss, qs)
    grid = np.linspace(0.0, ss[-1], 30)
    v, a = 0.5 * robot.v_max, 0.5 * robot.a_max
    ours = toppra_profile(path, grid, v, a)
    assert isinstance(ours, PathSpeed)
    theirs = toppra.algorithm.TOPPRA(
        [
            toppra.constraint.JointVelocityConstraint(np.column_stack([-v, v])),
            toppra.constraint.JointAccelerationConstraint(np.column_stack([-a, a])),
        ],
        path,
        gridpoints=grid,
        parametrizer="ParametrizeConstAccel",
    ).compute_trajectory(0.0, 0.0)
    assert theirs is not None
    assert ours.duration == pytest.approx(float(theirs.duration), rel=1e-12)
    t = np.linspace(0.0, ours.duration, 333)
    q, qd, qdd = evaluate(ours, path, t)
    assert q == pytest.approx(theirs(t), abs=1e-12)
    assert qd == pytest.approx(theirs(t, 1), abs=1e-12)
    assert qdd == pytest.approx(theirs(t, 2), abs=1e-9)


def test_joint_spline_is_toppras_spline(robot: RobotModel) -> None:
    """JointSpline equals toppra.SplineInterpolator (not-a-knot) in q, dq/ds and d2q/ds2."""
    import toppra

    from motion.path_profile import JointSpline

    for m in (4, 7, 25):
        qs = _wavy_path(robot, 7, m, 0.5)
        steps = np.linalg.norm(np.diff(qs, axis=0), axis=1)
        ss = np.concatenate([[0.0], np.cumsum(steps)])
        ours = JointSpline(ss, qs)
        theirs = toppra.SplineInterpolator(ss, qs, bc_type="not-a-knot")
        s = np.linspace(0.0, ss[-1], 211)
        for order, tol in ((0, 1e-12), (1, 1e-10), (2, 1e-8)):
            assert ours(s, order) == pytest.approx(theirs(s, order), abs=tol)
        assert ours.dof == 7
        assert list(ours.path_interval) == [0.0, ss[-1]]
        with pytest.raises(InvalidValueError):
            ours(s, 3)


def test_timing_on_joint_spline_matches_toppras_spline(robot: RobotModel) -> None:
    """TOPP-RA through JointSpline and through toppra's own spline and TOPPRA: same profile."""
    import toppra
    import toppra.algorithm

    from motion.path_profile import JointSpline, _constraints, toppra_profile

    qs = _wavy_path(robot, 7, 16, 0.5)
    ss = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(qs, axis=0), axis=1))])
    grid = np.linspace(0.0, ss[-1], 16)
    v, a = 0.485 * robot.v_max, 0.485 * robot.a_max
    ours = toppra_profile(JointSpline(ss, qs), grid, v, a)
    algo = toppra.algorithm.TOPPRA(
        list(_constraints(tuple(v), tuple(a))),
        toppra.SplineInterpolator(ss, qs, bc_type="not-a-knot"),
        gridpoints=grid,
    )
    algo.compute_parameterization(0.0, 0.0)
    speed = np.maximum(np.asarray(algo.problem_data.sd_vec), 0.0)
    assert ours.speed == pytest.approx(speed, rel=1e-9, abs=1e-12)


def test_no_stall_on_coarse_grids(robot: RobotModel, monkeypatch) -> None:
    """Servoed paths timed on a deliberately coarse grid never stall near the end (sane durations)."""
    import motion.path_profile as path_profile
    import motion.timing as timing
    from motion.cartesian import servo_line, servo_settings
    from motion.controller import make_controller

    monkeypatch.setattr(path_profile, "GRID_PER_INTERVAL", 1)
    monkeypatch.setattr(path_profile, "MIN_GRIDPOINTS", 16)
    ctrl = make_controller("osqp", robot, settings=servo_settings())
    rng = np.random.default_rng(1)
    q = servo_line(ctrl, robot.home_q, np.array([0.5, 0.0, 0.3])).q_end
    timed = 0
    while timed < 25:
        goal = rng.uniform([0.35, -0.35, 0.06], [0.75, 0.35, 0.45])
        try:
            path = servo_line(ctrl, q, goal)
        except Exception:
            continue
        traj = timing.time_path(path.q_rad, robot)
        # <= 0.7 m of TCP travel at half speed: a few seconds at most
        assert 0.0 < traj.duration < 4.0
        _assert_within(
            robot, traj, robot.cell.joint_velocity_scale, robot.cell.accel_scale
        )
        q = path.q_end
        timed += 1


@pytest.mark.parametrize(
    "bad", [True, "0.5", None, 0.0, -0.1, 1.5, float("nan"), float("inf")]
)
def test_check_scale_refuses_what_is_not_a_fraction(bad: object) -> None:
    """check_scale refuses bools, strings, None, 0, negatives, > 1 and non-finite values by name."""
    from motion.timing import check_scale

    with pytest.raises(InvalidValueError) as err:
        check_scale("accel_scale", bad)
    assert err.value.name == "accel_scale"


def test_check_scale_takes_numbers_in_the_unit_interval() -> None:
    """check_scale takes Python and NumPy numbers in (0, 1] and returns a float."""
    from motion.timing import check_scale

    assert check_scale("s", 1) == 1.0
    assert check_scale("s", 0.005) == 0.005  # a contact move's share of a 0.01 cell
    assert check_scale("s", np.float64(0.25)) == 0.25
    assert type(check_scale("s", np.float32(0.5))) is float
