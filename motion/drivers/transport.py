"""What the lbr-stack driver needs from a ROS 2 connection, and the message shapes.

Two transports implement :class:`RosTransport`: rosbridge (JSON over
WebSocket, :mod:`motion.drivers.rosbridge_transport`) and rclpy
(:mod:`motion.drivers.rclpy_transport`). Both hand the driver plain
dictionaries shaped like the ROS messages' JSON form (the form rosbridge
speaks), so the driver has one code path.

Callbacks are called from the transport's own thread; the driver only puts
what they carry into thread-safe places.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np
from numpy.typing import NDArray

#: action_msgs/GoalStatus values (ROS 2).
STATUS_UNKNOWN = 0
STATUS_ACCEPTED = 1
STATUS_EXECUTING = 2
STATUS_CANCELING = 3
STATUS_SUCCEEDED = 4
STATUS_CANCELED = 5
STATUS_ABORTED = 6
STATUS_NAMES = {
    STATUS_UNKNOWN: "unknown",
    STATUS_ACCEPTED: "accepted",
    STATUS_EXECUTING: "executing",
    STATUS_CANCELING: "canceling",
    STATUS_SUCCEEDED: "succeeded",
    STATUS_CANCELED: "canceled",
    STATUS_ABORTED: "aborted",
}

#: control_msgs/action/FollowJointTrajectory result error codes.
TRAJECTORY_ERROR_CODES = {
    0: "SUCCESSFUL",
    -1: "INVALID_GOAL",
    -2: "INVALID_JOINTS",
    -3: "OLD_HEADER_TIMESTAMP",
    -4: "PATH_TOLERANCE_VIOLATED",
    -5: "GOAL_TOLERANCE_VIOLATED",
}

FOLLOW_JOINT_TRAJECTORY = "control_msgs/action/FollowJointTrajectory"
JOINT_STATE = "sensor_msgs/msg/JointState"


@dataclass(frozen=True)
class GoalOutcome:
    """How a goal ended, as the robot side reported it.

    Attributes:
        accepted: False when the goal was refused before it ran (rejected,
            no action server, malformed goal).
        status: action_msgs/GoalStatus value (4 succeeded, 5 canceled, 6 aborted).
        error_code: FollowJointTrajectory result error code (0 successful).
        text: The result's error string, or the bridge's refusal reason.
    """

    accepted: bool
    status: int
    error_code: int = 0
    text: str = ""

    @property
    def status_name(self) -> str:
        """Readable status ("succeeded", "aborted", ...)."""
        return STATUS_NAMES.get(self.status, f"status {self.status}")


FeedbackCallback = Callable[[dict[str, Any]], None]
OutcomeCallback = Callable[[GoalOutcome], None]
StateCallback = Callable[[dict[str, Any]], None]


class RosTransport(Protocol):
    """A ROS 2 connection the lbr driver can use."""

    endpoint: str

    def connect(self, timeout_s: float) -> None:
        """Connect; raise DriverConnectionError when the peer is unreachable."""
        ...

    def close(self) -> None:
        """Disconnect (idempotent)."""
        ...

    @property
    def is_connected(self) -> bool:
        """True while the connection is up."""
        ...

    def on_connection_lost(self, callback: Callable[[], None]) -> None:
        """Call ``callback`` once when an established connection drops."""
        ...

    def subscribe(self, topic: str, msg_type: str, callback: StateCallback) -> None:
        """Subscribe to ``topic``; ``callback`` gets each message as a dict."""
        ...

    def send_goal(
        self,
        action: str,
        action_type: str,
        goal: dict[str, Any],
        on_feedback: FeedbackCallback,
        on_outcome: OutcomeCallback,
    ) -> str:
        """Send an action goal; returns its id."""
        ...

    def cancel_goal(self, action: str, goal_id: str) -> None:
        """Ask the robot side to cancel the goal ``goal_id``."""
        ...


def duration_msg(seconds: float) -> dict[str, int]:
    """builtin_interfaces/Duration for ``seconds`` >= 0."""
    sec = math.floor(seconds)
    nanosec = round((seconds - sec) * 1e9)
    if nanosec >= 1_000_000_000:
        sec, nanosec = sec + 1, nanosec - 1_000_000_000
    return {"sec": int(sec), "nanosec": int(nanosec)}


def stamp_seconds(stamp: dict[str, Any] | None) -> float:
    """Seconds of a builtin_interfaces/Time dict (0.0 when missing)."""
    if not stamp:
        return 0.0
    return float(stamp.get("sec", 0)) + 1e-9 * float(stamp.get("nanosec", 0))


def trajectory_goal(
    joint_names: Sequence[str],
    t_s: NDArray[np.float64],
    q_rad: NDArray[np.float64],
    qd_rad_s: NDArray[np.float64],
    qdd_rad_s2: NDArray[np.float64],
    goal_time_tolerance_s: float = 0.5,
) -> dict[str, Any]:
    """A FollowJointTrajectory goal (JSON form) for sampled arrays.

    ``t_s`` (N,) seconds from the start (t_s[0] may be 0: the first point is
    where the arm is); ``q_rad``, ``qd_rad_s``, ``qdd_rad_s2`` (N, n_joints).
    A zero header stamp tells the controller to start on receipt.
    """
    points = [
        {
            "positions": [float(v) for v in q_rad[k]],
            "velocities": [float(v) for v in qd_rad_s[k]],
            "accelerations": [float(v) for v in qdd_rad_s2[k]],
            "effort": [],
            "time_from_start": duration_msg(float(t_s[k] - t_s[0])),
        }
        for k in range(len(t_s))
    ]
    return {
        "trajectory": {
            "header": {"stamp": {"sec": 0, "nanosec": 0}, "frame_id": ""},
            "joint_names": list(joint_names),
            "points": points,
        },
        "path_tolerance": [],
        "goal_tolerance": [],
        "goal_time_tolerance": duration_msg(goal_time_tolerance_s),
    }
