"""Robotiq gripper Modbus register maps: commands to registers, registers to status.

Robotiq grippers exchange byte arrays packed two per 16-bit register
(high byte first). The robot writes the *output* bytes (function 16, from
0x03E8 over RTU) and reads the *input* bytes (function 4, from 0x07D0).

2F-85 / 2F-140 (3 registers each way):

- out byte 0 action request: rACT bit 0 (activate), rGTO bit 3 (go to),
  rATR bit 4 (automatic release); bytes 1-2 reserved; byte 3 rPR position
  request (0 open .. 255 closed); byte 4 rSP speed; byte 5 rFR force.
- in byte 0 status: gACT bit 0, gGTO bit 3, gSTA bits 4-5 (3: activation
  complete), gOBJ bits 6-7 (0 moving, 1 contact while opening, 2 contact while
  closing, 3 at the requested position); byte 2 fault gFLT; byte 3 position
  request echo gPR; byte 4 position gPO; byte 5 current gCU.

3-Finger (the authors' gripper; 8 registers each way, basic simple control):

- out byte 0 action request: rACT bit 0, rMOD bits 1-2 (grasping mode:
  0 basic, 1 pinch, 2 wide, 3 scissor), rGTO bit 3, rATR bit 4; byte 1
  options (rICF bit 2 individual finger control, off here); byte 3 rPRA
  position (all fingers); byte 4 rSPA speed; byte 5 rFRA force.
- in byte 0 status: gACT bit 0, gMOD bits 1-2, gGTO bit 3, gIMC bits 4-5
  (3: activation and mode change complete), gSTA bits 6-7 (0 moving, 1 one or
  two fingers stopped early, 2 all fingers stopped early (an object), 3 at the
  requested position); byte 1 object status of fingers A, B, C, scissor (2 bits
  each, like gOBJ); byte 2 fault gFLT; byte 3 gPRA echo; byte 4 gPOA position.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

MODELS = ("2f85", "3f")
N_REGISTERS = {"2f85": 3, "3f": 8}
WRITE_ADDRESS_RTU = 0x03E8
READ_ADDRESS_RTU = 0x07D0

#: gFLT fault codes (both models).
FAULTS = {
    0x00: "",
    0x05: "action delayed: activation must complete first",
    0x06: "action delayed: mode change must complete first",
    0x07: "the activation bit must be set before an action",
    0x08: "maximum operating temperature exceeded",
    0x09: "no communication for at least 1 s",
    0x0A: "under minimum operating voltage",
    0x0B: "automatic release in progress",
    0x0C: "internal fault",
    0x0D: "activation fault",
    0x0E: "overcurrent",
    0x0F: "automatic release completed",
}
#: Faults that only delay an action (minor); the rest stop the gripper.
MINOR_FAULTS = frozenset({0x05, 0x06, 0x07, 0x09})


@dataclass(frozen=True)
class Command:
    """One output request.

    Attributes:
        activate: rACT.
        go: rGTO (move to the requested position).
        position: rPR / rPRA, 0 open .. 255 closed.
        speed: rSP / rSPA, 0..255.
        force: rFR / rFRA, 0..255.
        mode: rMOD, 3-Finger grasping mode (0 basic).
        auto_release: rATR.
    """

    activate: bool
    go: bool = False
    position: int = 0
    speed: int = 255
    force: int = 150
    mode: int = 0
    auto_release: bool = False


@dataclass(frozen=True)
class Status:
    """One decoded input array.

    Attributes:
        activated: Activation (and, 3-Finger, mode change) complete.
        activating: Activation in progress.
        go: gGTO echo.
        moving: The fingers are moving to the request.
        object_detected: Stopped by contact before the requested position.
        fault: gFLT code.
        position_request: gPR / gPRA echo, 0..255.
        position: gPO / gPOA, 0..255 (0 open).
        raw: The input bytes.
    """

    activated: bool
    activating: bool
    go: bool
    moving: bool
    object_detected: bool
    fault: int
    position_request: int
    position: int
    raw: tuple[int, ...]

    @property
    def fault_text(self) -> str:
        """The fault's meaning ("" when none)."""
        return FAULTS.get(self.fault, f"fault 0x{self.fault:02X}")


def _check_byte(name: str, value: int) -> int:
    v = int(value)
    if not 0 <= v <= 255:
        raise ValueError(f"{name}={value} outside 0..255")
    return v


def pack(data: Sequence[int]) -> list[int]:
    """Bytes to 16-bit registers, high byte first."""
    b = list(data) + [0] * (len(data) % 2)
    return [(b[i] << 8) | b[i + 1] for i in range(0, len(b), 2)]


def unpack(registers: Sequence[int]) -> list[int]:
    """16-bit registers to bytes, high byte first."""
    out: list[int] = []
    for r in registers:
        out += [(int(r) >> 8) & 0xFF, int(r) & 0xFF]
    return out


def encode(model: str, cmd: Command) -> list[int]:
    """The output registers of ``cmd`` for ``model``."""
    pos = _check_byte("position", cmd.position)
    spd = _check_byte("speed", cmd.speed)
    frc = _check_byte("force", cmd.force)
    action = int(cmd.activate) | (int(cmd.go) << 3) | (int(cmd.auto_release) << 4)
    if model == "2f85":
        data = [action, 0, 0, pos, spd, frc]
    elif model == "3f":
        action |= (int(cmd.mode) & 0x3) << 1
        data = [action, 0, 0, pos, spd, frc] + [0] * 10
    else:
        raise ValueError(f"unknown Robotiq model {model!r}")
    return pack(data)


def decode(model: str, registers: Sequence[int]) -> Status:
    """The status carried by the input registers of ``model``."""
    b = unpack(registers)
    if model == "2f85":
        sta = (b[0] >> 4) & 0x3
        obj = (b[0] >> 6) & 0x3
        return Status(
            activated=sta == 3,
            activating=sta == 1,
            go=bool(b[0] & 0x08),
            moving=bool(b[0] & 0x08) and obj == 0,
            object_detected=obj in (1, 2),
            fault=b[2] & 0x0F,
            position_request=b[3],
            position=b[4],
            raw=tuple(b),
        )
    if model == "3f":
        imc = (b[0] >> 4) & 0x3
        sta = (b[0] >> 6) & 0x3
        fingers = [(b[1] >> s) & 0x3 for s in (0, 2, 4)]
        return Status(
            activated=imc == 3,
            activating=imc in (1, 2),
            go=bool(b[0] & 0x08),
            moving=bool(b[0] & 0x08) and sta == 0,
            object_detected=sta in (1, 2) or any(f in (1, 2) for f in fingers),
            fault=b[2],
            position_request=b[3],
            position=b[4],
            raw=tuple(b),
        )
    raise ValueError(f"unknown Robotiq model {model!r}")
