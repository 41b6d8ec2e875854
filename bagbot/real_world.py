"""The real cell as a :class:`~bagbot.world.World`: camera, arm driver and gripper from the registries.

The cell config file (``[cell]``, ``[camera]``, ``[driver]``, ``[gripper]``,
``[gate]``) is read by :mod:`bagbot.cell_config`.

Safety: the world connects to the camera, the arm and the gripper when it is
made, so an unreachable host, wrong joint names or count, a gripper that does
not activate or an unplugged camera fail before anything moves. Between the
camera and the arm it measures the table in one depth frame and refuses to
start when the plane is not the cell's ``table_z_m`` (``bagbot.table_check``;
``accept_table_mismatch`` overrides). Every plan passes the safety gate
(:class:`motion.gate.SafetyGate`, on the cell of this config and the robot
model the world plans with) before the operator is asked and again, with the
measured joints, just before the driver gets it; whatever the driver is, built
in or from a plugin. A refused plan raises a
:class:`~motion.errors.PlanRefusedError`, a failed or declined execution a
:class:`~motion.errors.DriverError`; the runner records such a step as failed,
never as a training step.
"""

from __future__ import annotations

import logging
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from bagbot.cell_config import load_real_config
from bagbot.console import ask
from bagbot.real_driver import create_driver, create_gripper
from bagbot.real_settings import RealSettings
from bagbot.table_check import TableCheck, check_table
from motion.cell import Cell
from motion.drivers.base import Driver, ExecutionResult, Gripper
from motion.errors import DriverError, StartPoseMismatchError
from motion.gate import SafetyGate
from motion.plan import Plan
from perception.cameras.base import Camera
from perception.frames import RGBDFrame
from perception.geometry import CameraModel
from perception.profiles import BagProfile
from plugins.errors import ConfigError
from plugins.manager import PluginSet

#: The [real] defaults (camera, driver and gripper names): one place, RealSettings.
DEFAULTS = RealSettings()

log = logging.getLogger(__name__)

Confirm = Callable[[str], bool]


class OperatorDeclinedError(DriverError):
    """The operator answered no; nothing moved (no failure of the cell: not counted as one)."""

    #: Read by the loop: a decline is logged failed but is no execution failure.
    operator_declined = True

    def __init__(self, what: str) -> None:
        self.what = what
        super().__init__(f"the operator declined: {what}; nothing moved")


def console_confirm(question: str) -> bool:
    """Ask the operator (the question on stderr); only "y" or "yes" is a yes."""
    try:
        answer = ask(f"{question} [y/N] ")
    except (EOFError, OSError):  # no terminal: never a yes
        return False
    return answer.strip().lower() in ("y", "yes")


def playback_speed_scale(driver: Driver) -> float:
    """The fraction of the planned speed ``driver`` plays plans at (1: as planned).

    A driver that slows plans down says so in ``settings.playback_speed_scale``
    (the lbr-ros2 driver does); the prompt's motion time is the plan's over it.
    """
    settings = getattr(driver, "settings", None)
    return float(getattr(settings, "playback_speed_scale", 1.0))


def describe_plan(
    plan: Plan, driver_name: str, playback_speed_scale: float = 1.0
) -> str:
    """What will move, for the confirmation prompt."""
    pair = plan.primary.value + (
        f"+{plan.complementary.value}" if plan.complementary else ""
    )
    targets = ", ".join(
        f"{k} ({', '.join(f'{v:.3f}' for v in xyz)}) m"
        for k, xyz in plan.targets_m.items()
    )
    grips = (
        ", ".join(
            f"{e.command.value} after segment {e.after_segment}"
            for e in plan.gripper_events
        )
        or "none"
    )
    lines = [
        f"{driver_name}: {pair}, {len(plan.segments)} segments ({', '.join(s.name for s in plan.segments)}),"
        f" {plan.duration_s / playback_speed_scale:.1f} s of motion"
        + (
            f" at playback speed scale {playback_speed_scale:g}"
            if playback_speed_scale != 1.0
            else ""
        ),
        f"  targets: {targets or 'none'}",
        f"  gripper: {grips}",
        f"  plan check: {'passed' if plan.checked else 'NOT PASSED (will be refused)'}",
    ]
    return "\n".join(lines)


class RealWorld:
    """The real cell: observe with the camera, execute with the arm and the gripper."""

    name = "real"

    def __init__(
        self,
        camera_source: Camera,
        driver: Driver,
        gripper: Gripper | None,
        camera: CameraModel,
        profile: BagProfile,
        cell: Cell,
        confirm: Confirm | None = None,
        yes: bool = False,
        home_q: ArrayLike | None = None,
        home_tolerance_rad: float = 0.02,
        accept_table_mismatch: bool = False,
        gate: SafetyGate | None = None,
    ) -> None:
        """``gate`` judges every plan before the driver (default: one on ``cell``
        and the bundled robot model).
        """
        self.camera_source = camera_source
        self.driver = driver
        self.gripper = gripper
        self.camera = camera
        self.profile = profile
        self.cell = cell
        self.confirm = confirm or console_confirm
        self.yes = bool(yes)
        self.home_q = None if home_q is None else np.asarray(home_q, dtype=float)
        self.home_tolerance_rad = float(home_tolerance_rad)
        self.accept_table_mismatch = bool(accept_table_mismatch)
        self.table_check: TableCheck | None = None
        self.gate = gate if gate is not None else SafetyGate(cell=cell)
        self.last_outcome: Any = None  # a physical bag: no modelled outcome
        self.executed = 0
        self.failed = 0
        self._connected: list[str] = []
        #: How the arm and gripper are reached (make_real_world sets it; the step log records it).
        self.link: dict[str, Any] | None = None

    # ---- connection ----------------------------------------------------
    def connect(self) -> None:
        """Camera, the table check, then arm, then gripper (activation moves the fingers).

        Any failure closes what was opened and re-raises; the arm is never commanded
        here, and a table that does not match the cell stops it before the arm is
        even connected.
        """
        try:
            self.camera_source.start()
            self._connected.append("camera")
            self.table_check = check_table(
                self.camera_source.read(),
                self.camera,
                self.cell,
                accept_mismatch=self.accept_table_mismatch,
            )
            self.driver.connect()
            self._connected.append("driver")
            if self.gripper is not None:
                connect = getattr(self.gripper, "connect", None)
                if callable(connect):
                    connect()
                self._connected.append("gripper")
                self.gripper.activate()
        except BaseException:
            self.close()
            raise

    def close(self) -> None:
        """Release camera, gripper and arm connection (idempotent)."""
        if "camera" in self._connected:
            self.camera_source.stop()
        if "gripper" in self._connected:
            disconnect = getattr(self.gripper, "disconnect", None)
            if callable(disconnect):
                disconnect()
        if "driver" in self._connected:
            self.driver.close()
        self._connected.clear()

    # ---- the World protocol -------------------------------------------
    def reset(self, seed: int | None = None, start_step: int = 1) -> None:
        """Ask the operator to lay out the bag; reconnect a lost arm; check it is at the start pose."""
        layout = (
            "folded flat (task step 1)"
            if start_step == 1
            else "unfolded, opening not yet open (task step 2)"
        )
        question = (
            f"Lay the bag {layout} in the workspace; the gripper will open. Ready?"
        )
        if not self.yes and not self.confirm(question):
            raise OperatorDeclinedError(f"bag set-up for step {start_step}")
        if not getattr(self.driver, "connected", True):
            # A connection lost in an earlier step is re-made here, at set-up time,
            # never in the middle of a step.
            log.warning("arm connection was lost; reconnecting for the new episode")
            self.driver.close()
            self.driver.connect()
        if self.home_q is not None:
            q = self.driver.joint_state().position
            if float(np.max(np.abs(q - self.home_q))) > self.home_tolerance_rad:
                raise StartPoseMismatchError(
                    q.tolist(), self.home_q.tolist(), self.home_tolerance_rad
                )
        if self.gripper is not None:
            self.gripper.open()

    def observe(self) -> RGBDFrame:
        """One RGB-D frame from the camera."""
        return self.camera_source.read()

    def execute(self, plan: Plan) -> ExecutionResult:
        """Gate, describe, confirm (unless ``yes``) and run a plan; raise on any failure.

        The gate judges the plan before the operator is asked (a refused plan is
        never offered) and again with the measured joints right before the driver.
        """
        self.last_outcome = None
        try:
            self.gate.admit(plan)
        except BaseException:
            self.failed += 1
            raise
        speed = playback_speed_scale(self.driver)
        text = describe_plan(plan, getattr(self.driver, "name", "driver"), speed)
        log.info("about to move:\n%s", text)
        if not self.yes and not self.confirm(f"{text}\nMove the arm?"):
            self.failed += 1
            raise OperatorDeclinedError("motion")
        try:
            result = self.gate.execute(self.driver, plan, self.gripper)
        except BaseException:
            self.failed += 1
            raise
        if not result.success:  # a driver that reports instead of raising
            self.failed += 1
            raise DriverFailedError(result.message)
        self.executed += 1
        return result

    def info(self) -> dict[str, Any]:
        """JSON-ready description."""
        return {
            "name": self.name,
            "bag": getattr(self.profile, "name", str(self.profile)),
            "camera": self.camera.to_dict()
            if hasattr(self.camera, "to_dict")
            else None,
            "camera_source": getattr(
                self.camera_source, "name", type(self.camera_source).__name__
            ),
            "driver": getattr(self.driver, "name", type(self.driver).__name__),
            "gripper": getattr(self.gripper, "name", None)
            if self.gripper is not None
            else None,
            "executed": self.executed,
            "failed": self.failed,
            "table_check": self.table_check.to_dict()
            if self.table_check is not None
            else None,
        }

    def state_dict(self) -> dict[str, Any]:
        """Counts only: the bag's state is physical."""
        return {"executed": self.executed, "failed": self.failed}

    def load_state_dict(self, data: Mapping[str, Any]) -> None:
        """Restore the counts (the operator restores the bag)."""
        self.executed = int(data.get("executed", 0))
        self.failed = int(data.get("failed", 0))


class DriverFailedError(DriverError):
    """A driver reported an unsuccessful execution."""

    def __init__(self, message: str) -> None:
        super().__init__(f"execution failed: {message}")


def make_real_world(
    config: Any = None,
    seed: int = 0,
    *,
    camera: str = DEFAULTS.camera,
    driver: str = DEFAULTS.driver,
    gripper: str | None = DEFAULTS.gripper,
    host: str | None = None,
    port: int | None = None,
    gripper_port: str | None = None,
    tunnel: str | None = None,
    ca_file: str | None = None,
    insecure: bool = False,
    cell_config: str | Path | None = None,
    bag: str | None = None,
    yes: bool = False,
    confirm: Confirm | None = None,
    camera_options: Mapping[str, Any] | None = None,
    camera_source: Camera | None = None,
    allow_uncalibrated: bool = False,
    plugins: PluginSet | None = None,
    connect: bool = True,
    accept_table_mismatch: bool = False,
) -> RealWorld:
    """The "real" world factory (keyword options; see docs/running-on-the-robot.md).

    Options not given here are read from ``config.real`` when the run config
    has such a mapping. ``gripper=None`` (or "none") runs without a gripper.
    ``camera_source`` hands over a camera object instead of a registry name
    (e.g. a RealSenseCamera over an ``rs.software_device``). ``plugins`` is
    the plugin set the camera, driver and gripper names are looked up in (the
    run's, handed over by :func:`bagbot.run_parts.make_world`).
    """
    from motion.model import RobotModel
    from perception.profiles import load_profile

    extra = dict(getattr(config, "real", None) or {})
    camera = extra.get("camera", camera)
    driver = extra.get("driver", driver)
    gripper = extra.get("gripper", gripper)
    host = host if host is not None else extra.get("host")
    port = port if port is not None else extra.get("port")
    gripper_port = (
        gripper_port if gripper_port is not None else extra.get("gripper_port")
    )
    cell_config = cell_config if cell_config is not None else extra.get("cell_config")
    yes = bool(yes or extra.get("yes", False))
    tunnel = tunnel if tunnel is not None else extra.get("tunnel")
    ca_file = ca_file if ca_file is not None else extra.get("ca_file")
    insecure = bool(insecure or extra.get("insecure", False))
    accept_table_mismatch = bool(
        accept_table_mismatch or extra.get("accept_table_mismatch", False)
    )
    if camera_options is None:
        camera_options = extra.get("camera_options")
    bag = (
        bag
        or extra.get("bag")
        or getattr(getattr(config, "sim", None), "bag", None)
        or "bag1"
    )

    cfg = load_real_config(cell_config)
    if not cfg.calibrated and not allow_uncalibrated:
        raise ConfigError(
            cfg.source,
            "no [camera] T_base_camera: calibrate the camera first (bagbot calibrate) and pass --cell FILE.toml",
            "camera.T_base_camera",
        )
    if plugins is None:
        raise ConfigError(
            "real world",
            "no plugin set: the real cell builds its camera, arm and gripper from "
            "the plugin set it is handed (plugins=bagbot.registry.load())",
            "plugins",
        )
    arm = create_driver(
        plugins,
        driver,
        cfg,
        host=host,
        port=port,
        tunnel=tunnel,
        ca_file=ca_file,
        insecure=True if insecure else None,  # given only when asked for
    )
    hand = None
    if gripper not in (None, "", "none"):
        hand = create_gripper(
            plugins, gripper, cfg, insecure=bool(insecure), port=gripper_port
        )
    source = camera_source or plugins.cameras.create(
        camera, **dict(camera_options or {})
    )
    profile = load_profile(bag)
    model = RobotModel.load(cfg.cell)
    world = RealWorld(
        source,
        arm,
        hand,
        cfg.camera.model(),
        profile,
        cfg.cell,
        confirm=confirm,
        yes=yes,
        home_q=model.home_q,
        accept_table_mismatch=accept_table_mismatch,
        gate=SafetyGate(model, cfg.cell, cfg.gate),
    )
    from motion.drivers.link import link_record

    world.link = link_record(
        getattr(arm, "settings", None),
        getattr(getattr(hand, "settings", None), "port", None),
    )
    if not world.link["secure"]:
        log.warning("this run's robot link is INSECURE: %s", world.link)
    if connect:
        world.connect()
    log.info("real world ready: %s", world.info())
    return world
