"""A timed joint trajectory: arrays t, q, qd, qdd sampled at a fixed rate.

Shapes: ``t`` (N,) seconds from the segment start; ``q`` (N, 7) radians;
``qd`` (N, 7) rad/s; ``qdd`` (N, 7) rad/s^2.

The arrays are private read-only copies: a trajectory that passed the plan
check cannot be changed afterwards through a reference its maker kept.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from plugins.errors import InvalidValueError


@dataclass(frozen=True)
class Trajectory:
    """Joint positions, velocities and accelerations over time."""

    t: NDArray[np.float64]
    q: NDArray[np.float64]
    qd: NDArray[np.float64]
    qdd: NDArray[np.float64]

    def __post_init__(self) -> None:
        t = np.asarray(self.t, dtype=float)
        if t.ndim != 1 or t.size < 1:
            raise InvalidValueError("t", t.shape, "a 1-D array of >= 1 sample times")
        if t.size > 1 and np.any(np.diff(t) <= 0):
            raise InvalidValueError("t", "non-increasing", "strictly increasing times")
        for name in ("q", "qd", "qdd"):
            a = np.array(getattr(self, name), dtype=float)  # a copy of its own
            if a.ndim != 2 or a.shape[0] != t.size:
                raise InvalidValueError(
                    name, a.shape, f"an array of shape ({t.size}, n_joints)"
                )
            if not np.all(np.isfinite(a)):
                raise InvalidValueError(name, "non-finite", "finite values")
            a.setflags(write=False)
            object.__setattr__(self, name, a)
        t = t.copy()
        t.setflags(write=False)
        object.__setattr__(self, "t", t)

    @property
    def duration(self) -> float:
        """Duration in seconds (last sample time minus the first)."""
        return float(self.t[-1] - self.t[0])

    @property
    def n_joints(self) -> int:
        """Number of joints (7 for the iiwa)."""
        return int(self.q.shape[1])

    def sample(self, time_s: float) -> tuple[NDArray, NDArray, NDArray]:
        """(q, qd, qdd) at ``time_s`` by linear interpolation, clamped to the ends."""
        tt = float(np.clip(time_s, self.t[0], self.t[-1]))
        k = int(np.searchsorted(self.t, tt, side="right")) - 1
        k = min(max(k, 0), self.t.size - 1)
        if k == self.t.size - 1:
            return self.q[k].copy(), self.qd[k].copy(), self.qdd[k].copy()
        w = (tt - self.t[k]) / (self.t[k + 1] - self.t[k])

        def lerp(a: NDArray) -> NDArray:
            return (1.0 - w) * a[k] + w * a[k + 1]

        return lerp(self.q), lerp(self.qd), lerp(self.qdd)
