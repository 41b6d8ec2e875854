"""A plan: the timed segments and gripper events of one primitive pair.

A plan is what the motion wing hands to a driver, and only after the
independent plan check (``motion.check``) has passed it. The check's pass is
bound to the arrays it checked: ``check_digest`` is a SHA-256 of every
segment's arrays, flags and the gripper events, and drivers accept a plan only
when ``is_certified()`` (checked and the digest still matches). The arrays are
also read-only copies (``Trajectory``, ``Segment.tcp_m``).
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass, field
from enum import StrEnum
from typing import Any

import numpy as np

from motion.trajectory import Trajectory
from plugins.states import Primitive


class GripperCommand(StrEnum):
    """What a gripper event asks of the gripper."""

    OPEN = "open"
    CLOSE = "close"


@dataclass(frozen=True)
class GripperEvent:
    """A gripper command issued after segment ``after_segment`` finishes.

    Attributes:
        after_segment: Index of the segment it follows (-1: before the first).
        command: Open or close.
        position: Target opening 0..1 (1 fully open), None for the default.
    """

    after_segment: int
    command: GripperCommand
    position: float | None = None


@dataclass(frozen=True)
class Segment:
    """One timed Cartesian move of a primitive.

    Attributes:
        primitive: The primitive this segment belongs to.
        name: Short name ("approach", "descend", "pinch", "lift", ...).
        trajectory: The timed joint trajectory.
        contact: True during the contact phase of GRASP / SCRATCH / CLOSE,
            the only time fingertips may come close to the table.
        tcp_m: (N, 3) TCP positions of the joint path, metres, base frame.
    """

    primitive: Primitive
    name: str
    trajectory: Trajectory
    contact: bool = False
    tcp_m: Any = None

    def __post_init__(self) -> None:
        if self.tcp_m is not None:  # a read-only copy, like the trajectory's arrays
            tcp = np.array(self.tcp_m, dtype=float)
            tcp.setflags(write=False)
            object.__setattr__(self, "tcp_m", tcp)


@dataclass(frozen=True)
class Plan:
    """Segments and gripper events for one action, ready for a driver."""

    primary: Primitive
    complementary: Primitive | None
    segments: tuple[Segment, ...]
    gripper_events: tuple[GripperEvent, ...] = ()
    targets_m: dict[str, tuple[float, float, float]] = field(default_factory=dict)
    checked: bool = False
    check_digest: str = ""

    def digest(self) -> str:
        """SHA-256 (hex) of what the plan check judges and a driver executes."""
        h = hashlib.sha256()
        for seg in self.segments:
            tr = seg.trajectory
            h.update(f"{seg.primitive}|{seg.name}|{bool(seg.contact)}|".encode())
            for a in (tr.t, tr.q, tr.qd, tr.qdd):
                h.update(f"{a.shape}".encode())
                h.update(np.ascontiguousarray(a, dtype=float).tobytes())
        for e in self.gripper_events:
            h.update(f"|{e.after_segment}:{e.command}:{e.position}".encode())
        return h.hexdigest()

    def is_certified(self) -> bool:
        """True when the plan passed the check and is unchanged since."""
        return bool(self.checked) and self.check_digest == self.digest()

    @property
    def duration_s(self) -> float:
        """Total motion time, seconds (gripper time not included)."""
        return float(sum(s.trajectory.duration for s in self.segments))

    def summary(self) -> dict[str, Any]:
        """A compact JSON-ready summary for logs."""
        return {
            "primary": self.primary.value,
            "complementary": self.complementary.value if self.complementary else None,
            "segments": [s.name for s in self.segments],
            "duration_s": round(self.duration_s, 4),
            "gripper_events": [
                [e.after_segment, e.command.value] for e in self.gripper_events
            ],
            "targets_m": {k: list(v) for k, v in self.targets_m.items()},
            "checked": self.checked,
        }
