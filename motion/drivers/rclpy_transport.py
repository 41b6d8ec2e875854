"""rclpy transport for the lbr driver, for hosts with a ROS 2 install.

Thin on purpose: it maps the :class:`~motion.drivers.transport.RosTransport`
calls onto an rclpy node (a JointState subscription, a FollowJointTrajectory
action client) spun on a background executor thread, and converts messages to
and from the same JSON-shaped dicts rosbridge uses, so the driver's logic is
shared and tested through the rosbridge transport.

Untested here: rclpy is not pip-installable, so neither CI nor the development
machine can import it. ``make_transport`` picks it only when
``importlib.util.find_spec("rclpy")`` finds it (transport "rclpy" or "auto").
"""

from __future__ import annotations

import importlib
import logging
import threading
import uuid
from collections.abc import Callable
from typing import Any

from motion.drivers.transport import (
    STATUS_UNKNOWN,
    FeedbackCallback,
    GoalOutcome,
    OutcomeCallback,
    StateCallback,
)
from motion.errors import DriverConnectionError

log = logging.getLogger(__name__)


def _to_dict(msg: Any) -> dict[str, Any]:
    """A ROS message as nested dicts/lists (rosidl_runtime_py when available)."""
    convert = importlib.import_module("rosidl_runtime_py.convert")
    return convert.message_to_ordereddict(msg)


class RclpyTransport:
    """ROS 2 directly, through an rclpy node."""

    def __init__(self, node_name: str = "bagbot_lbr_driver") -> None:
        self.node_name = node_name
        self.endpoint = "rclpy (ROS_DOMAIN_ID from the environment)"
        self._node: Any = None
        self._executor: Any = None
        self._thread: threading.Thread | None = None
        self._clients: dict[str, Any] = {}
        self._handles: dict[str, Any] = {}

    def connect(self, timeout_s: float) -> None:
        """Start a node; fail when the action server does not appear in time."""
        try:
            rclpy = importlib.import_module("rclpy")
            executors = importlib.import_module("rclpy.executors")
        except ImportError as exc:
            raise DriverConnectionError(
                self.endpoint, "rclpy is not importable (source ROS 2 first)"
            ) from exc
        if not rclpy.ok():
            rclpy.init()
        self._node = rclpy.create_node(self.node_name)
        self._executor = executors.MultiThreadedExecutor()
        self._executor.add_node(self._node)
        self._thread = threading.Thread(
            target=self._executor.spin, daemon=True, name="rclpy-spin"
        )
        self._thread.start()
        self._timeout_s = timeout_s

    def close(self) -> None:
        """Destroy the node and stop spinning (idempotent)."""
        if self._executor is not None:
            self._executor.shutdown()
        if self._node is not None:
            self._node.destroy_node()
        self._node = self._executor = None

    @property
    def is_connected(self) -> bool:
        """True while the node exists (DDS has no connection to lose)."""
        return self._node is not None

    def on_connection_lost(self, callback: Callable[[], None]) -> None:
        """DDS has no connection; staleness is left to the watchdog."""

    def subscribe(self, topic: str, msg_type: str, callback: StateCallback) -> None:
        """Subscribe with a depth-1 queue."""
        pkg, _, name = msg_type.split("/")
        cls = getattr(importlib.import_module(f"{pkg}.msg"), name)
        self._node.create_subscription(cls, topic, lambda m: callback(_to_dict(m)), 1)

    def send_goal(
        self,
        action: str,
        action_type: str,
        goal: dict[str, Any],
        on_feedback: FeedbackCallback,
        on_outcome: OutcomeCallback,
    ) -> str:
        """Send the goal; outcomes arrive from the executor thread."""
        set_message = importlib.import_module("rosidl_runtime_py.set_message")
        action_mod = importlib.import_module("rclpy.action")
        pkg, _, name = action_type.split("/")
        cls = getattr(importlib.import_module(f"{pkg}.action"), name)
        client = self._clients.get(action)
        if client is None:
            client = action_mod.ActionClient(self._node, cls, action)
            self._clients[action] = client
        if not client.wait_for_server(timeout_sec=self._timeout_s):
            raise DriverConnectionError(self.endpoint, f"no action server {action}")
        msg = cls.Goal()
        set_message.set_message_fields(msg, goal)
        goal_id = uuid.uuid4().hex
        future = client.send_goal_async(
            msg, feedback_callback=lambda fb: on_feedback(_to_dict(fb.feedback))
        )

        def on_response(fut: Any) -> None:
            handle = fut.result()
            if not handle.accepted:
                on_outcome(
                    GoalOutcome(
                        accepted=False, status=STATUS_UNKNOWN, text="goal rejected"
                    )
                )
                return
            self._handles[goal_id] = handle

            def on_result(rfut: Any) -> None:
                res = rfut.result()
                on_outcome(
                    GoalOutcome(
                        accepted=True,
                        status=int(res.status),
                        error_code=int(res.result.error_code),
                        text=str(res.result.error_string),
                    )
                )

            handle.get_result_async().add_done_callback(on_result)

        future.add_done_callback(on_response)
        return goal_id

    def cancel_goal(self, action: str, goal_id: str) -> None:
        """Cancel through the goal handle (no-op if it was never accepted)."""
        handle = self._handles.get(goal_id)
        if handle is not None:
            handle.cancel_goal_async()
