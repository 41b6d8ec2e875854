"""The Robotiq driver against pymodbus's own server running a simulated gripper on 127.0.0.1."""

from __future__ import annotations

import pytest
from hypothesis import given
from hypothesis import strategies as st

pytest.importorskip("pymodbus")

from pymodbus import FramerType
from robotiq_sim import GripperFaults, RobotiqModbusServer, SimulatedRobotiq

from motion.drivers import robotiq_registers as regs
from motion.drivers.base import Gripper
from motion.drivers.robotiq import RobotiqGripper, RobotiqSettings
from motion.errors import DriverConnectionError, GripperError
from plugins.errors import InvalidValueError

pytestmark = pytest.mark.robot


@pytest.fixture
def robotiq():
    """Start simulated grippers behind Modbus servers; stop them afterwards."""
    servers: list[RobotiqModbusServer] = []

    def start(
        model: str = "3f", framer: FramerType = FramerType.SOCKET, **kwargs
    ) -> RobotiqModbusServer:
        server = RobotiqModbusServer(
            SimulatedRobotiq(model, **kwargs), framer=framer
        ).start()
        servers.append(server)
        return server

    yield start
    for server in servers:
        server.stop()


def gripper_for(
    server, model: str = "3f", scheme: str = "tcp", **overrides
) -> RobotiqGripper:
    settings = RobotiqSettings(
        port=f"{scheme}://127.0.0.1:{server.port}",
        model=model,
        poll_period_s=0.01,
        activation_timeout_s=0.6,
        motion_timeout_s=1.0,
        **overrides,
    )
    gripper = RobotiqGripper(settings)
    gripper.connect()
    return gripper


def test_three_finger_activate_close_on_object_open(robotiq):
    """3-Finger over Modbus TCP: activates, closes onto an object at 180/255, opens."""
    server = robotiq("3f", object_at=180)
    gripper = gripper_for(server)
    try:
        assert isinstance(gripper, Gripper)
        assert gripper.activate().activated
        closed = gripper.close()
        assert closed.object_detected and closed.position == pytest.approx(
            1 - 180 / 255
        )
        opened = gripper.open()
        assert opened.position == pytest.approx(1.0) and not opened.object_detected
    finally:
        gripper.disconnect()
    command = server.gripper.writes[-2]
    assert command[0] & 0b1001 == 0b1001 and command[3:6] == [255, 200, 150]


def test_two_finger_rtu_framing_close_to_position(robotiq):
    """2F-85 with RTU frames over TCP: close to an opening of 0.5 without an object."""
    server = robotiq("2f85", framer=FramerType.RTU)
    gripper = gripper_for(server, model="2f85", scheme="rtu+tcp")
    try:
        gripper.activate()
        status = gripper.close(0.5)
    finally:
        gripper.disconnect()
    assert status.position == pytest.approx(1 - 128 / 255)
    assert not status.object_detected
    assert server.gripper.writes[-1][3] == 128


def test_fault_gripper_never_activates(robotiq):
    """A gripper stuck in activation: GripperError after the timeout, before any arm motion."""
    server = robotiq("3f", faults=GripperFaults(never_activates=True))
    gripper = gripper_for(server)
    try:
        with pytest.raises(
            GripperError, match=r"activation did not complete within 0\.6 s"
        ):
            gripper.activate()
    finally:
        gripper.disconnect()


def test_fault_activation_fault_code(robotiq):
    """The gripper reports fault 0x0D: GripperError naming it."""
    server = robotiq("2f85", faults=GripperFaults(activation_fault=True))
    gripper = gripper_for(server, model="2f85")
    try:
        with pytest.raises(GripperError, match=r"fault 0x0D \(activation fault\)"):
            gripper.activate()
    finally:
        gripper.disconnect()


def test_fault_overcurrent_while_closing(robotiq):
    """An overcurrent fault during a move: GripperError naming it."""
    server = robotiq("3f", faults=GripperFaults(fault_while_moving=0x0E))
    gripper = gripper_for(server)
    try:
        gripper.activate()
        with pytest.raises(GripperError, match="overcurrent"):
            gripper.close()
    finally:
        gripper.disconnect()


def test_fault_move_before_activation(robotiq):
    """Closing a gripper that is not activated is refused."""
    server = robotiq("3f")
    gripper = gripper_for(server)
    try:
        with pytest.raises(GripperError, match="not activated"):
            gripper.close()
    finally:
        gripper.disconnect()
    assert server.gripper.writes == []


def test_fault_gripper_unreachable():
    """No Modbus peer: DriverConnectionError naming the port."""
    gripper = RobotiqGripper(RobotiqSettings(port="tcp://127.0.0.1:9", timeout_s=0.3))
    with pytest.raises(DriverConnectionError, match=r"tcp://127\.0\.0\.1:9"):
        gripper.connect()


def test_bad_settings_are_named():
    """Out-of-range speed and unknown models are InvalidValueErrors."""
    with pytest.raises(InvalidValueError, match="speed"):
        RobotiqSettings(speed=300)
    with pytest.raises(InvalidValueError, match="model"):
        RobotiqSettings(model="hand-e-9000")
    with pytest.raises(InvalidValueError, match="port"):
        RobotiqGripper(RobotiqSettings(port="tcp://nohostport")).connect()


@given(
    st.lists(st.integers(0, 255), min_size=2, max_size=16).filter(
        lambda b: len(b) % 2 == 0
    )
)
def test_pack_unpack_round_trip(data):
    """Bytes survive packing into registers, high byte first."""
    assert regs.unpack(regs.pack(data)) == data


@given(
    st.booleans(),
    st.booleans(),
    st.integers(0, 255),
    st.integers(0, 255),
    st.integers(0, 255),
)
def test_encode_places_fields(act, go, pos, spd, frc):
    """Action bits and position/speed/force land in bytes 0, 3, 4, 5 for both models."""
    for model in regs.MODELS:
        data = regs.unpack(regs.encode(model, regs.Command(act, go, pos, spd, frc)))
        assert data[0] & 1 == act and (data[0] >> 3) & 1 == go
        assert data[3:6] == [pos, spd, frc]
        assert len(data) == 2 * regs.N_REGISTERS[model]
