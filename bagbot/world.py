"""The World protocol: where plans are executed and frames come from.

The simulated bag world (``bagbot.sim``) and the real cell (camera, arm,
gripper) implement it alike, so the runner's training step is the same code
for both. Worlds are registered by name through the ``register_worlds`` hook.
"""

from __future__ import annotations

from typing import Any, Protocol, runtime_checkable

from motion.drivers.base import ExecutionResult
from motion.plan import Plan
from perception.frames import RGBDFrame


@runtime_checkable
class World(Protocol):
    """A place with a bag, an object, a camera and an arm."""

    name: str

    def reset(self, seed: int | None = None, start_step: int = 1) -> None:
        """Set up a new episode starting at task step 1 (folded) or 2 (expanded)."""
        ...

    def observe(self) -> RGBDFrame:
        """Capture one RGB-D frame of the table."""
        ...

    def execute(self, plan: Plan) -> ExecutionResult:
        """Execute a checked plan; the world changes accordingly."""
        ...

    def info(self) -> dict[str, Any]:
        """A JSON-ready description (bag profile, pose, camera, driver)."""
        ...

    def close(self) -> None:
        """Release the camera and the drivers."""
        ...
