"""The watchdog's decisions and the driver's time scaling, without any I/O."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from plans import HOME, cosine_move

from motion.drivers.lbr_ros2 import scaled
from motion.drivers.transport import duration_msg, trajectory_goal
from motion.drivers.watchdog import TrajectoryWatchdog, WatchdogLimits

pytestmark = pytest.mark.robot

LIMITS = WatchdogLimits(
    stale_state_s=0.2,
    feedback_timeout_s=0.3,
    accept_timeout_s=0.5,
    max_tracking_error_rad=0.05,
    tracking_lag_s=0.1,
)
TRAJ = cosine_move(HOME, HOME + 0.3, 1.0)


def dog() -> TrajectoryWatchdog:
    return TrajectoryWatchdog(TRAJ.t, TRAJ.q, LIMITS, sent_at_s=100.0)


def test_on_plan_is_quiet():
    """Measured = planned at the same time, fresh state and feedback: no fault."""
    q, _, _ = TRAJ.sample(0.5)
    assert dog().check(100.5, q, 100.49, 100.48) is None


def test_lag_inside_the_window_is_tolerated():
    """The arm 80 ms behind the host clock is not a tracking error (window 100 ms)."""
    q, _, _ = TRAJ.sample(0.42)
    assert dog().check(100.5, q, 100.49, 100.48) is None


def test_each_fault_is_named():
    """Stale state, missing feedback, stale feedback, tracking and controller error each trip."""
    q, _, _ = TRAJ.sample(0.5)
    assert "joint states stale" in dog().check(100.5, q, 100.25, 100.48).reason
    assert "no action feedback" in dog().check(100.6, q, 100.59, None).reason
    assert "action feedback stale" in dog().check(100.5, q, 100.49, 100.1).reason
    assert (
        "tracking error"
        in dog()
        .check(100.5, q + np.array([0.06, -0.06, 0, 0, 0, 0, 0]), 100.49, 100.48)
        .reason
    )
    assert (
        "controller-reported"
        in dog().check(100.5, q, 100.49, 100.48, np.full(7, 0.07)).reason
    )


@settings(max_examples=40, deadline=None)
@given(st.floats(0.05, 1.0), st.floats(20.0, 200.0))
def test_scaling_keeps_the_path_and_slows_it(scale, rate):
    """scaled(): same start and end, duration / scale, velocities x scale, accelerations x scale^2, <= rate."""
    out = scaled(TRAJ, scale, rate)
    assert np.allclose(out.q[[0, -1]], TRAJ.q[[0, -1]])
    assert out.duration == pytest.approx(TRAJ.duration / scale)
    assert np.max(np.abs(out.qd)) <= np.max(np.abs(TRAJ.qd)) * scale + 1e-12
    assert np.max(np.abs(out.qdd)) <= np.max(np.abs(TRAJ.qdd)) * scale**2 + 1e-12
    assert np.all(np.diff(out.t)[:-1] >= 1.0 / rate - 1e-9)


@given(st.floats(0.0, 1e5, allow_nan=False))
def test_duration_message_round_trips(seconds):
    """builtin_interfaces/Duration keeps nanosecond precision and a valid nanosec field."""
    msg = duration_msg(seconds)
    assert 0 <= msg["nanosec"] < 1_000_000_000
    assert msg["sec"] + 1e-9 * msg["nanosec"] == pytest.approx(seconds, abs=1e-6)


def test_goal_message_shape():
    """The FollowJointTrajectory goal carries names, one point per sample, times from 0."""
    goal = trajectory_goal(
        ["a", "b"],
        np.array([0.0, 0.5]),
        np.zeros((2, 2)),
        np.zeros((2, 2)),
        np.zeros((2, 2)),
    )
    traj = goal["trajectory"]
    assert traj["joint_names"] == ["a", "b"] and len(traj["points"]) == 2
    assert traj["points"][1]["time_from_start"] == {"sec": 0, "nanosec": 500_000_000}


def test_offset_along_the_path_is_a_time_lag_not_an_error():
    """An offset equal to a small time shift along the path is within the lag window."""
    q, _, _ = TRAJ.sample(0.55)
    assert dog().tracking_error(q, 0.5) < 1e-9
