"""A simulated Robotiq gripper behind pymodbus's own Modbus server, on 127.0.0.1.

The register model follows the Robotiq manuals' byte layout (see
``motion/drivers/robotiq_registers.py``): commands written to the output
registers (function 16 at 0x03E8) drive a small state machine (reset,
activation taking ``activation_s``, fingers moving at a speed-dependent rate,
an optional object that stops them while closing), and the input registers
(function 4 at 0x07D0) report it. Faults: never activating, an activation
fault code, a fault while moving.
"""

from __future__ import annotations

import asyncio
import socket
import threading
import time
from dataclasses import dataclass

from pymodbus import FramerType
from pymodbus.server import ModbusTcpServer
from pymodbus.simulator import DataType, SimData, SimDevice

WRITE, READ = 0x03E8, 0x07D0


@dataclass
class GripperFaults:
    """What the simulated gripper does wrong."""

    never_activates: bool = False
    activation_fault: bool = False
    fault_while_moving: int = 0


class SimulatedRobotiq:
    """The gripper's state machine, advanced on each status read."""

    def __init__(
        self,
        model: str = "3f",
        object_at: int | None = None,
        faults: GripperFaults | None = None,
    ) -> None:
        self.model = model
        self.n_regs = 3 if model == "2f85" else 8
        self.object_at = object_at
        self.faults = faults or GripperFaults()
        self.out = [0] * (2 * self.n_regs)
        self.activated = False
        self.activation_started: float | None = None
        self.position = 0.0
        self.last_update = time.monotonic()
        self.obj = 0
        self.fault = 0
        self.activation_s = 0.15
        self.writes: list[list[int]] = []

    def write(self, registers: list[int]) -> None:
        """Take a command (output registers)."""
        data: list[int] = []
        for r in registers:
            data += [(r >> 8) & 0xFF, r & 0xFF]
        self.update()
        self.out[: len(data)] = data
        self.writes.append(data)
        self.obj = 0

    def update(self) -> None:
        """Advance the state machine to now."""
        now = time.monotonic()
        dt, self.last_update = now - self.last_update, now
        act, go = bool(self.out[0] & 1), bool(self.out[0] & 8)
        request, speed = self.out[3], self.out[4]
        if not act:
            self.activated, self.activation_started, self.fault = False, None, 0
            return
        if not self.activated:
            if self.activation_started is None:
                self.activation_started = now
            if self.faults.activation_fault and now - self.activation_started > 0.05:
                self.fault = 0x0D
            elif (
                not self.faults.never_activates
                and now - self.activation_started >= self.activation_s
            ):
                self.activated = True
            return
        if not go or self.obj:
            return
        rate = 300.0 + 6.0 * speed  # counts per second, brisk for fast tests
        step = rate * dt
        target = float(request)
        if self.object_at is not None and target > self.object_at >= self.position:
            target = float(self.object_at)
        if abs(target - self.position) <= step:
            self.position = target
            self.obj = 2 if target < request else 3
            if self.faults.fault_while_moving:
                self.fault = self.faults.fault_while_moving
        else:
            self.position += step if target > self.position else -step

    def status_registers(self) -> list[int]:
        """The input registers now."""
        self.update()
        act, go = self.out[0] & 1, (self.out[0] >> 3) & 1
        pos = round(self.position)
        if self.model == "2f85":
            sta = 3 if self.activated else (1 if act else 0)
            data = [
                act | (go << 3) | (sta << 4) | (self.obj << 6),
                0,
                self.fault,
                self.out[3],
                pos,
                0,
            ]
        else:
            imc = 3 if self.activated else (1 if act else 0)
            sta = {0: 0, 2: 2, 3: 3}.get(self.obj, 0)
            fingers = self.obj | (self.obj << 2) | (self.obj << 4)
            data = [
                act | (go << 3) | (imc << 4) | (sta << 6),
                fingers,
                self.fault,
                self.out[3],
                pos,
                0,
            ] + [0] * 10
        return [(data[i] << 8) | data[i + 1] for i in range(0, len(data), 2)]


class RobotiqModbusServer:
    """pymodbus's TCP server for one simulated gripper, on its own loop thread."""

    def __init__(
        self,
        gripper: SimulatedRobotiq,
        device_id: int = 9,
        framer: FramerType = FramerType.SOCKET,
    ) -> None:
        self.gripper = gripper
        self.device_id = device_id
        self.framer = framer
        with socket.socket() as sock:
            sock.bind(("127.0.0.1", 0))
            self.port = sock.getsockname()[1]
        self._loop: asyncio.AbstractEventLoop | None = None
        self._server: ModbusTcpServer | None = None
        self._thread: threading.Thread | None = None

    async def _action(self, fc, start_address, address, count, registers, values):
        if fc == 16 and values:
            self.gripper.write(list(values))
        elif fc == 4:
            regs = self.gripper.status_registers()
            registers[: len(regs)] = regs
        return None

    def start(self) -> RobotiqModbusServer:
        """Serve on 127.0.0.1:port."""
        n = self.gripper.n_regs
        device = SimDevice(
            id=self.device_id,
            simdata=(
                [SimData(0, values=False, datatype=DataType.BITS)],
                [SimData(0, values=False, datatype=DataType.BITS)],
                [SimData(WRITE, count=n, values=0, datatype=DataType.REGISTERS)],
                [SimData(READ, count=n, values=0, datatype=DataType.REGISTERS)],
            ),
            action=self._action,
        )
        ready = threading.Event()

        async def main() -> None:
            self._loop = asyncio.get_running_loop()
            self._server = ModbusTcpServer(
                device, address=("127.0.0.1", self.port), framer=self.framer
            )
            ready.set()
            await self._server.serve_forever()

        def run() -> None:
            asyncio.run(main())

        self._thread = threading.Thread(target=run, daemon=True, name="robotiq-sim")
        self._thread.start()
        ready.wait(5)
        deadline = time.monotonic() + 5
        while time.monotonic() < deadline:  # wait until the port accepts
            with socket.socket() as sock:
                if sock.connect_ex(("127.0.0.1", self.port)) == 0:
                    break
            time.sleep(0.02)
        return self

    def stop(self) -> None:
        """Shut the server down."""
        if self._loop is None or self._server is None:
            return
        fut = asyncio.run_coroutine_threadsafe(self._server.shutdown(), self._loop)
        try:
            fut.result(3)
        finally:
            if self._thread is not None:
                self._thread.join(3)
