"""The physics driver: streams a certified plan to the simulated iiwa's joint servos.

It implements :class:`motion.drivers.base.Driver`. Every plan first passes
its :class:`motion.gate.SafetyGate` (certification, the box, the re-run plan
check, the start against the *simulated* joints); then each segment's joint
trajectory is sampled at the cell's driver rate (100 Hz by default) and each
sample held as the servo set point (position and velocity) for the physics
steps until the next one. Gripper events run between segments on the
simulated hand (:class:`bagbot.physics.grasp.PhysicsGripper`), the arm's set
point held meanwhile. Reported per plan:

* ``tcp_events_m``: the TCP at each segment end, from the simulated joints;
* ``max_tracking_error_rad``: the worst |q_sim - q_plan| over the samples;
* the contact monitor's forbidden table contacts (:attr:`last_contacts`).
"""

from __future__ import annotations

import logging
from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

from bagbot.physics.contacts import ContactMonitor, TableContact
from bagbot.physics.grasp import PhysicsGripper
from bagbot.physics.sim import CellSim
from motion.drivers.base import ExecutionResult, Gripper, JointState
from motion.drivers.gripper_events import run_gripper_events
from motion.errors import DriverConnectionError
from motion.gate import GateSettings, SafetyGate
from motion.model import RobotModel
from motion.plan import Plan

log = logging.getLogger(__name__)


class PhysicsDriver:
    """Executes gated plans on the simulated arm (see module docstring)."""

    name = "mujoco"

    def __init__(
        self,
        sim: CellSim,
        model: RobotModel | None = None,
        gate: SafetyGate | None = None,
    ) -> None:
        self.sim = sim
        self.model = model if model is not None else RobotModel.load(sim.cell)
        self.rate_hz = float(sim.cell.driver_rate_hz)
        self.gate = (
            gate
            if gate is not None
            else SafetyGate(self.model, sim.cell, GateSettings())
        )
        self.gripper = PhysicsGripper(sim, self.hold)
        self.monitor = ContactMonitor(sim)
        self._connected = False
        self._segment = "idle"
        self._contact_phase = False
        self.last_contacts: list[TableContact] = []
        self.last_tracking_rad: list[float] = []

    @property
    def segment(self) -> str:
        """The plan segment being streamed: "start" before the first, "idle" between plans."""
        return self._segment

    # ------------------------------------------------------------ protocol
    def connect(self) -> None:
        """Connect (the simulation is always there)."""
        self._connected = True

    def close(self) -> None:
        """Disconnect."""
        self._connected = False

    def joint_state(self) -> JointState:
        """The simulated joints."""
        return JointState(
            position=self.sim.arm_q(),
            velocity=self.sim.arm_qd(),
            stamp_s=self.sim.time_s,
            names=tuple(self.model.joint_names),
        )

    def set_joint_state(self, q: Sequence[float]) -> None:
        """Put the arm at ``q`` (7,) rad, at rest (resets)."""
        self.sim.set_arm(self.model.check_q(np.asarray(q, dtype=float)))

    def stop(self) -> None:
        """Nothing runs in the background: execution is synchronous."""

    # ------------------------------------------------------------ physics
    def hold(self, seconds: float) -> None:
        """Step ``seconds`` with the arm's set point held (gripper moves, settling)."""
        q = self.sim.data.ctrl[self.sim.pos_act].copy()
        self.sim.command(q, np.zeros(7))
        for _ in range(self.sim.steps_for(seconds)):
            self.sim.step()
            self.monitor.check(self._segment, self._contact_phase)

    def execute(self, plan: Plan, gripper: Gripper | None = None) -> ExecutionResult:
        """Run a plan the gate admits (PlanRefusedError otherwise) on the physics."""
        if not self._connected:
            raise DriverConnectionError(
                "mujoco", "not connected (call connect() first)"
            )
        # a refused plan reports nothing of the last one
        self.last_contacts, self.last_tracking_rad = [], []
        self.gate.admit(plan, self.sim.arm_q())
        return self.stream(plan, gripper)

    def stream(self, plan: Plan, gripper: Gripper | None = None) -> ExecutionResult:
        """Stream ``plan`` with no gate: only :meth:`execute` and tests call it."""
        grip = gripper if gripper is not None else self.gripper
        self.monitor.clear()
        times: list[float] = []
        qs: list[NDArray[np.float64]] = []
        grip_log: list[str] = []
        tcp_events: list[tuple[str, str, tuple[float, float, float]]] = []
        errors: list[float] = []
        try:
            self._stream_segments(plan, grip, grip_log, times, qs, tcp_events, errors)
        finally:
            # also after a diverged physics: the next set-up's settling is no
            # contact phase, and the contacts seen before the error are kept
            self._segment, self._contact_phase = "idle", False
            self.last_contacts = list(self.monitor.events)
            self.last_tracking_rad = errors
            if self.last_contacts:
                log.warning(
                    "contact monitor: %d forbidden table contacts, first %s",
                    len(self.last_contacts),
                    self.last_contacts[0].to_dict(),
                )
        return ExecutionResult(
            success=True,
            t=np.asarray(times, dtype=float),
            q=np.array(qs) if qs else np.zeros((0, 7)),
            max_tracking_error_rad=max(errors) if errors else 0.0,
            message="ok",
            gripper_log=grip_log,
            tcp_events_m=tcp_events,
        )

    def _stream_segments(
        self,
        plan: Plan,
        grip: Gripper,
        grip_log: list[str],
        times: list[float],
        qs: list[NDArray[np.float64]],
        tcp_events: list[tuple[str, str, tuple[float, float, float]]],
        errors: list[float],
    ) -> None:
        """Stream every segment and its gripper events, appending to the logs given."""
        dt = 1.0 / self.rate_hz
        substeps = self.sim.steps_for(dt)
        self._segment, self._contact_phase = "start", False
        run_gripper_events(plan, -1, grip, grip_log)
        for k, seg in enumerate(plan.segments):
            tr = seg.trajectory
            self._segment, self._contact_phase = seg.name, bool(seg.contact)
            samples = np.append(np.arange(tr.t[0], tr.t[-1], dt), tr.t[-1])
            worst = 0.0
            for tk in samples:
                q, qd, _ = tr.sample(float(tk))
                self.sim.command(q, qd)
                for _ in range(substeps):
                    self.sim.step()
                    self.monitor.check(seg.name, seg.contact)
                q_sim = self.sim.arm_q()
                worst = max(worst, float(np.max(np.abs(q_sim - q))))
                times.append(self.sim.time_s)
                qs.append(q_sim)
            errors.append(worst)
            tcp = tuple(float(v) for v in self.sim.tcp_m())
            tcp_events.append((seg.primitive.value, seg.name, tcp))  # type: ignore[arg-type]
            run_gripper_events(plan, k, grip, grip_log)
