"""Small, in-limit plans for the robot suite, built directly from trajectory arrays.

The plans are short smooth moves (a cosine profile of 0.1 rad per joint at
most, well inside every joint's position, velocity and acceleration limit)
starting at the home pose. They are certified (checked flag and digest) only
through ``motion.check.certify``, i.e. after the plan check passes.
"""

from __future__ import annotations

import numpy as np

from motion.check import certify, checker_for
from motion.plan import GripperCommand, GripperEvent, Plan, Segment
from motion.robot_data import load_joint_data
from motion.trajectory import Trajectory
from plugins.states import Primitive

#: Driver timings for the loopback peer: every wait short, so a fault shows in a second.
FAST = dict(
    connect_timeout_s=1.0,
    first_state_timeout_s=1.0,
    stale_state_s=0.2,
    feedback_timeout_s=0.25,
    accept_timeout_s=0.5,
    max_tracking_error_rad=0.05,
    tracking_lag_s=0.15,
    result_margin_s=0.6,
    cancel_timeout_s=1.0,
)

#: The arm's default home (the peers start there, as a real arm waits at it).
HOME = load_joint_data()[1]


def cosine_move(
    q_from: np.ndarray, q_to: np.ndarray, duration_s: float, rate_hz: float = 100.0
) -> Trajectory:
    """A rest-to-rest move with a cosine velocity profile."""
    t = np.linspace(0.0, duration_s, round(duration_s * rate_hz) + 1)
    s = 0.5 - 0.5 * np.cos(np.pi * t / duration_s)
    sd = 0.5 * np.pi / duration_s * np.sin(np.pi * t / duration_s)
    sdd = 0.5 * (np.pi / duration_s) ** 2 * np.cos(np.pi * t / duration_s)
    dq = q_to - q_from
    return Trajectory(
        t=t, q=q_from + np.outer(s, dq), qd=np.outer(sd, dq), qdd=np.outer(sdd, dq)
    )


def small_plan(
    q0: np.ndarray = HOME,
    delta_rad: float = 0.1,
    duration_s: float = 0.5,
    segments: int = 2,
    checked: bool = True,
    with_gripper: bool = True,
) -> Plan:
    """A GRASP-like plan: out and back, with a close event after the first segment."""
    q_a = np.asarray(q0, dtype=float)
    q_b = q_a + delta_rad * np.array([1.0, 0.5, -0.5, 0.5, 1.0, -1.0, 1.0])
    segs = []
    points = [q_a, q_b]
    for k in range(segments):
        traj = cosine_move(points[k % 2], points[(k + 1) % 2], duration_s)
        tcp = checker_for().points(traj.q)[1]  # the real TCP path, metres
        segs.append(Segment(Primitive.GRASP, f"seg{k}", traj, contact=False, tcp_m=tcp))
    events = (
        (GripperEvent(0, GripperCommand.CLOSE, 0.2),)
        if with_gripper and segments > 1
        else ()
    )
    plan = Plan(
        primary=Primitive.GRASP,
        complementary=Primitive.LIFT,
        segments=tuple(segs),
        gripper_events=events,
    )
    if not checked:
        return plan
    return certify(plan)
