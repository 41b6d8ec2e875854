"""Robot-driver latencies on loopback: connect, goal to first feedback, cancel to result, Modbus read.

Run: ``.venv/bin/python benchmarks/robot_loopback.py [--runs N]``. Prints one table.
The arm peer is the tests' rosbridge server (``tests/robot/rosbridge_server.py``,
joint states at 100 Hz, feedback at 50 Hz), the gripper peer pymodbus's server
with the simulated Robotiq register model. Loopback numbers are a floor: the
network to the robot PC and rosbridge's own ROS 2 hops add to them.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import threading
import time
from pathlib import Path

_here = str(
    Path(__file__).resolve().parent
)  # keep benchmarks/motion.py from shadowing motion
sys.path[:] = [p for p in sys.path if str(Path(p or ".").resolve()) != _here]
sys.path.insert(0, str(Path(_here).parent / "tests" / "robot"))

import numpy as np  # noqa: E402
from plans import HOME, cosine_move  # noqa: E402
from robotiq_sim import RobotiqModbusServer, SimulatedRobotiq  # noqa: E402
from rosbridge_server import ACTION, JOINT_STATES, LBR_JOINTS, RosbridgeTestServer  # noqa: E402

from bagbot.cli.arg_types import count  # noqa: E402
from motion.drivers.lbr_ros2 import LbrRos2Driver  # noqa: E402
from motion.drivers.lbr_settings import LbrRos2Settings  # noqa: E402
from motion.drivers.robotiq import RobotiqGripper, RobotiqSettings  # noqa: E402
from motion.drivers.rosbridge_transport import RosbridgeTransport  # noqa: E402
from motion.drivers.transport import (  # noqa: E402
    FOLLOW_JOINT_TRAJECTORY,
    JOINT_STATE,
    trajectory_goal,
)


def ms(values: list[float]) -> str:
    """Median and max, milliseconds."""
    return f"{1e3 * statistics.median(values):10.2f} {1e3 * max(values):9.2f}"


def arm_rows(runs: int) -> list[tuple[str, list[float]]]:
    """Connect, first feedback, cancel round trip and state gaps against the rosbridge peer."""
    server = RosbridgeTestServer(q0=HOME).start()
    traj = cosine_move(HOME, HOME + 0.1, 1.0)
    goal = trajectory_goal(LBR_JOINTS, traj.t, traj.q, traj.qd, traj.qdd)
    connect, first_fb, cancel, gaps = [], [], [], []
    for _ in range(runs):
        t0 = time.perf_counter()
        driver = LbrRos2Driver(LbrRos2Settings(host="127.0.0.1", port=server.port))
        driver.connect()
        connect.append(time.perf_counter() - t0)
        driver.close()
        transport = RosbridgeTransport("127.0.0.1", server.port)
        transport.connect(2.0)
        stamps: list[float] = []
        transport.subscribe(
            JOINT_STATES,
            JOINT_STATE,
            lambda _m, s=stamps: s.append(time.perf_counter()),
        )
        fb, done = threading.Event(), threading.Event()
        sent = time.perf_counter()
        gid = transport.send_goal(
            ACTION,
            FOLLOW_JOINT_TRAJECTORY,
            goal,
            lambda _m, e=fb: e.set(),
            lambda _o, e=done: e.set(),
        )
        fb.wait(2.0)
        first_fb.append(time.perf_counter() - sent)
        time.sleep(0.3)
        t_cancel = time.perf_counter()
        transport.cancel_goal(ACTION, gid)
        done.wait(2.0)
        cancel.append(time.perf_counter() - t_cancel)
        time.sleep(0.2)
        gaps += list(np.diff(stamps))
        transport.close()
        server.arm.set(HOME, np.zeros(7))
    server.stop()
    return [
        ("connect + first joint state + name check", connect),
        ("goal sent -> first action feedback", first_fb),
        ("cancel sent -> canceled result (arm held)", cancel),
        ("gap between received joint states (100 Hz)", gaps),
    ]


def gripper_rows(reads: int = 100) -> list[tuple[str, list[float]]]:
    """Status read round trip against pymodbus's server."""
    server = RobotiqModbusServer(SimulatedRobotiq("3f")).start()
    gripper = RobotiqGripper(RobotiqSettings(port=f"tcp://127.0.0.1:{server.port}"))
    gripper.connect()
    times = []
    for _ in range(reads):
        t0 = time.perf_counter()
        gripper.status()
        times.append(time.perf_counter() - t0)
    gripper.disconnect()
    server.stop()
    return [("Modbus TCP status read (3-Finger model)", times)]


def main() -> None:
    """Measure and print the table."""
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--runs", type=count(1), default=5)
    args = parser.parse_args()
    rows = arm_rows(args.runs) + gripper_rows()
    print(f"{'quantity (loopback)':<46}{'median ms':>10} {'max ms':>9}")
    for name, values in rows:
        print(f"{name:<46}{ms(values)}")


if __name__ == "__main__":
    main()
