"""The execution watchdog: stale joint states, stale feedback, tracking error.

Pure logic, no I/O: the driver's loop feeds it the newest joint state, the
times things were last received and the controller's own reported error, and
asks whether to stop. Times are the host's monotonic clock (the robot PC's
clock may differ from the host's, so message stamps are not compared).

The tracking error is measured against the plan *with a time window*: the
controller starts the trajectory when the goal reaches it, a little after it
was sent, so the arm may lag the host's clock by up to ``tracking_lag_s``. The
error at elapsed time e is the smallest ∞-norm distance between the measured
joints and the plan anywhere in [e - lag, e + lag].
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from motion.errors import WatchdogError


@dataclass(frozen=True)
class WatchdogLimits:
    """Bounds that stop the arm.

    Attributes:
        stale_state_s: Longest gap between joint states, seconds.
        feedback_timeout_s: Longest gap between action feedback messages once
            the goal runs, seconds (the lbr stack's controller sends ~20 Hz).
        accept_timeout_s: Longest wait for the first feedback after sending.
        max_tracking_error_rad: Largest |q_measured - q_planned|, radians.
        tracking_lag_s: Time window for the plan comparison, seconds.
    """

    stale_state_s: float = 0.25
    feedback_timeout_s: float = 0.5
    accept_timeout_s: float = 1.0
    max_tracking_error_rad: float = 0.08
    tracking_lag_s: float = 0.2


class TrajectoryWatchdog:
    """Watches one running trajectory goal.

    Args:
        t_s: (N,) sample times of the commanded trajectory, seconds from its start.
        q_rad: (N, n) commanded joint positions, radians.
        limits: The bounds.
        sent_at_s: Monotonic time the goal was sent.
    """

    def __init__(
        self,
        t_s: NDArray[np.float64],
        q_rad: NDArray[np.float64],
        limits: WatchdogLimits,
        sent_at_s: float,
    ) -> None:
        self.t_s = np.asarray(t_s, dtype=float) - float(t_s[0])
        self.q_rad = np.asarray(q_rad, dtype=float)
        self.limits = limits
        self.sent_at_s = float(sent_at_s)
        self.worst_tracking_error_rad = 0.0

    def planned(self, elapsed_s: NDArray[np.float64]) -> NDArray[np.float64]:
        """(M, n) planned positions at the times ``elapsed_s`` (clamped to the ends)."""
        e = np.clip(np.atleast_1d(elapsed_s), 0.0, self.t_s[-1])
        return np.stack(
            [
                np.interp(e, self.t_s, self.q_rad[:, j])
                for j in range(self.q_rad.shape[1])
            ],
            axis=1,
        )

    def tracking_error(
        self, q_measured_rad: NDArray[np.float64], elapsed_s: float
    ) -> float:
        """Smallest ∞-norm distance to the plan within the lag window, radians."""
        lag = self.limits.tracking_lag_s
        window = np.linspace(elapsed_s - lag, elapsed_s + lag, 9)
        diffs = np.abs(self.planned(window) - np.asarray(q_measured_rad)[None, :])
        return float(np.min(np.max(diffs, axis=1)))

    def check(
        self,
        now_s: float,
        q_measured_rad: NDArray[np.float64] | None,
        state_rx_s: float | None,
        feedback_rx_s: float | None,
        controller_error_rad: NDArray[np.float64] | None = None,
    ) -> WatchdogError | None:
        """The reason to stop now, or None.

        Args:
            now_s: Monotonic time now.
            q_measured_rad: (n,) newest measured positions, radians.
            state_rx_s: When that joint state arrived (monotonic), or None.
            feedback_rx_s: When the newest action feedback arrived, or None.
            controller_error_rad: (n,) the controller's own desired - actual.
        """
        lim = self.limits
        since_sent = now_s - self.sent_at_s
        state_age = (
            since_sent
            if state_rx_s is None
            else now_s - max(state_rx_s, self.sent_at_s)
        )
        if state_age > lim.stale_state_s:
            return WatchdogError(
                "joint states stale, age in s", state_age, lim.stale_state_s
            )
        if feedback_rx_s is None:
            if since_sent > lim.accept_timeout_s:
                return WatchdogError(
                    "no action feedback since the goal was sent, s",
                    since_sent,
                    lim.accept_timeout_s,
                )
        elif now_s - feedback_rx_s > lim.feedback_timeout_s:
            return WatchdogError(
                "action feedback stale, age in s",
                now_s - feedback_rx_s,
                lim.feedback_timeout_s,
            )
        if q_measured_rad is not None:
            err = self.tracking_error(q_measured_rad, since_sent)
            self.worst_tracking_error_rad = max(self.worst_tracking_error_rad, err)
            if err > lim.max_tracking_error_rad:
                return WatchdogError(
                    "tracking error in rad", err, lim.max_tracking_error_rad
                )
        if controller_error_rad is not None and len(controller_error_rad):
            cerr = float(np.max(np.abs(controller_error_rad)))
            self.worst_tracking_error_rad = max(self.worst_tracking_error_rad, cerr)
            if cerr > lim.max_tracking_error_rad:
                return WatchdogError(
                    "controller-reported tracking error in rad",
                    cerr,
                    lim.max_tracking_error_rad,
                )
        return None
