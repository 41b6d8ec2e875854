"""``bagbot execute`` end to end against the loopback lbr peer (and the simulated Robotiq)."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("roslibpy")
pytest.importorskip("pymodbus")

from plans import HOME
from robotiq_sim import GripperFaults, RobotiqModbusServer, SimulatedRobotiq
from rosbridge_server import LBR_JOINTS

from bagbot.cli.main import main

pytestmark = pytest.mark.robot


# Starts off home lean the arm back (HOME - d): leaning forward by 0.1 rad on every
# joint brings the 3-Finger's (the default gripper's) finger A below the table margin,
# which the plan check refuses before anything moves.


def args_for(server, *extra: str) -> list[str]:
    return ["execute", *extra, "--host", "127.0.0.1", "--port", str(server.port)]


def one_error_line(capsys) -> str:
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1, err
    return err[0]


def test_grasp_lift_runs_on_the_planner_plan(rosbridge, capsys):
    """A real planned, checked GRASP+LIFT runs segment by segment and ends back at the start."""
    server = rosbridge()
    code = main(
        args_for(
            server, "grasp+lift", "--at", "0.6,0.0,0.02", "--height", "0.15", "--yes"
        )
    )
    out = capsys.readouterr().out
    assert code == 0, out
    assert "plan check: passed" in out and "done: 5 segments" in out
    assert [s for _, s in server.record.results] == [4] * 5
    assert np.allclose(server.arm.snapshot()[0], HOME, atol=1e-3)


def test_home_moves_back_with_a_checked_joint_move(rosbridge):
    """``execute home`` from 0.1 rad off brings the arm to the start pose."""
    server = rosbridge(q0=HOME - 0.1)
    assert main([*args_for(server, "home"), "--yes"]) == 0
    assert np.allclose(server.arm.snapshot()[0], HOME, atol=1e-6)


def test_home_goes_to_the_cells_own_home(rosbridge, tmp_path):
    """``execute home --cell-config`` with ``[cell] home_q_rad``: the arm ends at that home."""
    home = [
        -0.7,
        0.5,
        0.0,
        -1.05,
        0.0,
        1.6,
        0.0,
    ]  # beside the bag, tool down, 0.41 m up
    cell = tmp_path / "cell.toml"
    cell.write_text(f"[cell]\nhome_q_rad = {home}\n", encoding="utf-8")
    start = np.asarray(home)
    start[[0, 3]] += 0.1  # 0.1 rad off, toward the box's middle
    server = rosbridge(q0=start)
    code = main([*args_for(server, "home"), "--cell-config", str(cell), "--yes"])
    assert code == 0
    assert np.allclose(server.arm.snapshot()[0], home, atol=1e-6)


def test_without_yes_nothing_moves(rosbridge, capsys):
    """No terminal to confirm on: the answer is no, exit 1, no goal sent."""
    server = rosbridge(q0=HOME - 0.1)
    assert main(args_for(server, "home")) == 1
    assert "not confirmed" in capsys.readouterr().err
    assert not server.record.goals


def test_unreachable_host_exits_2(capsys):
    """Nothing at the host: one error line naming the endpoint, exit 2."""
    code = main(["execute", "home", "--host", "127.0.0.1", "--port", "9", "--yes"])
    assert code == 2
    assert "ws://127.0.0.1:9" in one_error_line(capsys)


def test_wrong_joint_names_exit_2(rosbridge, capsys):
    """A robot with other joint names: exit 2 before anything moves."""
    server = rosbridge(
        joint_names=tuple(n.replace("lbr_", "iiwa_") for n in LBR_JOINTS)
    )
    assert main([*args_for(server, "home"), "--yes"]) == 2
    assert "joint names" in one_error_line(capsys)
    assert not server.record.goals


def test_joint_count_exit_2(rosbridge, capsys):
    """A 6-joint robot: exit 2."""
    server = rosbridge(joint_names=LBR_JOINTS[:6], q0=HOME[:6])
    assert main([*args_for(server, "home"), "--yes"]) == 2
    assert "joint count: expected 7, got 6" in one_error_line(capsys)


def test_gripper_not_activating_exit_2(rosbridge, capsys, tmp_path):
    """A Robotiq that never activates: exit 2, no arm goal was sent."""
    server = rosbridge(q0=HOME - 0.1)
    grip = RobotiqModbusServer(
        SimulatedRobotiq("3f", faults=GripperFaults(never_activates=True))
    ).start()
    try:
        code = main(
            [
                *args_for(server, "home"),
                "--gripper",
                "robotiq",
                "--gripper-port",
                f"tcp://127.0.0.1:{grip.port}",
                "--cell-config",
                str(fast_gripper_config(tmp_path)),
                "--yes",
            ]
        )
    finally:
        grip.stop()
    assert code == 2
    assert "gripper: activation did not complete" in one_error_line(capsys)
    assert not server.record.goals


def fast_gripper_config(tmp_path):
    path = tmp_path / "cell.toml"
    path.write_text("[gripper]\nactivation_timeout_s = 0.5\npoll_period_s = 0.01\n")
    return path


def test_bad_point_exits_2_before_connecting(capsys):
    """A malformed --at is named, exit 2, no connection tried."""
    assert (
        main(
            [
                "execute",
                "grasp+lift",
                "--at",
                "0.6,zero,0.02",
                "--host",
                "127.0.0.1",
                "--port",
                "9",
            ]
        )
        == 2
    )
    assert "--at='0.6,zero,0.02' is invalid" in one_error_line(capsys)


def test_execution_fault_exits_3(rosbridge, capsys):
    """The controller aborts mid-way: exit 3, the message says the arm stopped."""
    from rosbridge_server import Faults

    server = rosbridge(q0=HOME - 0.2, faults=Faults(abort_at_s=0.1))
    assert main([*args_for(server, "home"), "--yes"]) == 3
    assert "execution failed, arm stopped: trajectory goal aborted" in one_error_line(
        capsys
    )
    assert server.wait_arm_still()
