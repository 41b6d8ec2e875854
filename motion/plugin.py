"""Built-in plugin of the motion wing: registers what the wing provides.

Factories import their modules lazily, so loading the plugins does not load
Pinocchio until a driver is actually created.
"""

from __future__ import annotations

from plugins.hookspecs import Register, hookimpl
from plugins.lazy import LazyFactory

# imported when used, their signatures seen by the registry (options checked by name)
_dry_run_driver = LazyFactory("motion.drivers.dry_run", "DryRunDriver")
_dry_run_gripper = LazyFactory("motion.drivers.dry_run", "SimulatedGripper")


@hookimpl
def register_drivers(register: Register) -> None:
    """Register the dry-run driver (executes checked plans on the kinematic model)."""
    register(
        "dry-run",
        _dry_run_driver,
        description="executes checked plans on the kinematic iiwa model; nothing moves",
    )


@hookimpl
def register_grippers(register: Register) -> None:
    """Register the simulated gripper that goes with the dry-run driver."""
    register(
        "dry-run",
        _dry_run_gripper,
        description="simulated parallel gripper (open / close are instantaneous)",
    )


@hookimpl
def register_primitives(register: Register) -> None:
    """Register the eight primitives of the paper (one module each, motion/primitives/)."""
    from motion.primitives import BUILTIN_SPECS

    for spec in BUILTIN_SPECS:
        register(spec.name, spec, description=spec.description)
