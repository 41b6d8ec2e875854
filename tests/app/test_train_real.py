"""``bagbot train --world real`` end to end against the loopback arm and gripper peers.

The arm is the rosbridge-protocol test server of ``tests/robot`` (joint states
follow the goals in real time), the gripper pymodbus's server with the
simulated Robotiq, the camera the ``files`` source holding a frame rendered by
the sim world (so perception sees a real bag layout in the default camera's view).
"""

from __future__ import annotations

import io
import json
import sys
from pathlib import Path

import numpy as np
import pytest

from bagbot.cli.main import main
from bagbot.cli.run_options import config_from_args
from bagbot.cli.train_cmd import add_parser
from bagbot.run_dir import write_meta
from motion.robot_data import load_joint_data
from plugins.errors import BagbotError

ROBOT_TESTS = Path(__file__).resolve().parents[1] / "robot"
#: The arm's default home (the peers start there, as a real arm waits at it).
HOME = load_joint_data()[1]


def _train_args(argv: list[str]):
    import argparse

    parser = argparse.ArgumentParser()
    add_parser(parser.add_subparsers())
    return parser.parse_args(["train", *argv])


def test_real_flags_reach_the_world_factory(monkeypatch, tmp_path):
    """Every real-cell flag lands in config.real, which the registry's factory receives."""
    import bagbot.real_world

    seen = {}

    class Stop(BagbotError):
        pass

    def capture(config=None, seed=0, **kwargs):
        seen["real"] = dict(config.real)
        seen["kwargs"] = kwargs
        raise Stop("captured")

    monkeypatch.setattr(bagbot.real_world, "make_real_world", capture)
    args = _train_args(
        [
            "--world=real",
            "--camera=files",
            "--camera-file=c.png",
            "--driver=lbr-ros2",
            "--gripper=robotiq",
            "--host=10.0.0.2",
            "--port=9091",
            "--gripper-port=tcp://10.0.0.3:502",
            "--cell=cell.toml",
            "--yes",
            "--accept-table-mismatch",
        ]
    )
    config = config_from_args(args)
    from bagbot.run_parts import make_world

    with pytest.raises(Stop):
        make_world(config, seed=3)
    assert set(seen["kwargs"]) == {"plugins"}  # the run's plugin set, handed over
    here = Path.cwd()  # the files a run names are kept absolute (a resume reads them)
    assert seen["real"] == {
        "camera": "files",
        "camera_options": {"color": str(here / "c.png")},
        "driver": "lbr-ros2",
        "gripper": "robotiq",
        "host": "10.0.0.2",
        "port": 9091,
        "gripper_port": "tcp://10.0.0.3:502",
        "cell_config": str(here / "cell.toml"),
        "yes": True,
        "insecure": False,
        "accept_table_mismatch": True,
    }


def test_real_section_of_the_toml_config(tmp_path):
    """A [real] table in --config sets the same options; flags override it."""
    path = tmp_path / "run.toml"
    path.write_text(
        'world = "real"\n[real]\nhost = "robot.local"\nport = 9090\ngripper = "none"\n'
    )
    config = config_from_args(_train_args(["--config", str(path), "--port", "9999"]))
    assert config.world == "real"
    assert dict(config.real)["host"] == "robot.local"
    assert dict(config.real)["port"] == 9999
    assert dict(config.real)["gripper"] is None  # "none": no gripper


def test_bad_real_value_is_a_config_error(tmp_path, capsys):
    """A port out of range in [real]: one line naming real.port, exit 2."""
    path = tmp_path / "run.toml"
    path.write_text("[real]\nport = 70000\n")
    assert main(["train", "--config", str(path), "--run-dir", str(tmp_path / "r")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "real.port" in err[0]
    assert not (tmp_path / "r").exists()


def test_missing_cell_calibration_exits_2(tmp_path, capsys):
    """A cell config without the camera's T_base_camera: one clear line, exit 2, no run dir."""
    cell = tmp_path / "cell.toml"
    cell.write_text("[cell]\nspeed_scale = 0.3\n")
    run_dir = tmp_path / "run"
    code = main(
        [
            "train",
            "--world",
            "real",
            "--camera",
            "files",
            "--camera-file",
            str(tmp_path / "none.png"),
            "--host",
            "127.0.0.1",
            "--port",
            "9",
            "--cell",
            str(cell),
            "--run-dir",
            str(run_dir),
        ]
    )
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2
    assert len(err) == 1 and "T_base_camera" in err[0] and "bagbot calibrate" in err[0]
    assert not run_dir.exists()


@pytest.fixture
def loopback_cell(tmp_path):
    """A rendered sim frame, a calibrated cell config, and the arm and gripper peers."""
    pytest.importorskip("roslibpy")
    pytest.importorskip("pymodbus")
    pytest.importorskip("websockets")
    sys.path.insert(0, str(ROBOT_TESTS))
    from robotiq_sim import RobotiqModbusServer, SimulatedRobotiq
    from rosbridge_server import RosbridgeTestServer

    from bagbot.sim.world import SimWorld
    from perception.cameras.files import save_frame
    from perception.geometry import default_camera

    world = SimWorld(None, seed=0)
    world.reset(start_step=1)
    paths = save_frame(world.observe(), tmp_path / "frame")
    world.close()
    cell = tmp_path / "cell.toml"
    cell.write_text(
        f"[camera]\nT_base_camera = {default_camera().T_base_camera.tolist()}\n\n"
        "[driver]\nconnect_timeout_s = 1.0\nfirst_state_timeout_s = 1.0\n"
        "stale_state_s = 0.5\n\n"
        "[gripper]\nactivation_timeout_s = 0.5\npoll_period_s = 0.01\n"
    )
    arm = RosbridgeTestServer(q0=HOME).start()
    grip = RobotiqModbusServer(SimulatedRobotiq("3f", object_at=200)).start()
    try:
        yield {"frame": paths, "cell": cell, "arm": arm, "gripper": grip}
    finally:
        arm.stop()
        grip.stop()
        sys.path.remove(str(ROBOT_TESTS))


def _real_argv(rig, run_dir: Path, *extra: str) -> list[str]:
    return [
        "train",
        "--world",
        "real",
        "--camera",
        "files",
        "--camera-file",
        str(rig["frame"]["color"]),
        "--depth-file",
        str(rig["frame"]["depth"]),
        "--host",
        "127.0.0.1",
        "--port",
        str(rig["arm"].port),
        "--gripper-port",
        f"tcp://127.0.0.1:{rig['gripper'].port}",
        "--cell",
        str(rig["cell"]),
        "--steps-per-state",
        "1",
        "--seed",
        "1",
        "--run-dir",
        str(run_dir),
        *extra,
    ]


@pytest.mark.robot
def test_train_real_runs_steps_over_loopback(loopback_cell, tmp_path, monkeypatch):
    """--yes and a scripted gate: perceive, plan on the cell, move the loopback arm, learn."""
    run_dir = tmp_path / "run"
    answers = io.StringIO("y\n" * 8)
    monkeypatch.setattr(sys, "stdin", answers)
    code = main(_real_argv(loopback_cell, run_dir, "--yes", "--max-records", "2"))
    assert code == 0
    records = [
        json.loads(line) for line in (run_dir / "steps.jsonl").read_text().splitlines()
    ]
    assert len(records) == 2
    assert answers.tell() == 4  # the gate asked once per step ("y\n" twice)
    executed = [r for r in records if r["status"] == "executed"]
    assert executed, [r["message"] for r in records]
    assert all(r["plan"]["checked"] for r in executed)
    assert all(r["counted"] for r in records)
    assert loopback_cell["arm"].record.goals  # the arm really received goals
    assert loopback_cell["gripper"].gripper.writes  # and the gripper commands
    saved = (run_dir / "config.toml").read_text()
    assert (
        f"port = {loopback_cell['arm'].port}" in saved and 'camera = "files"' in saved
    )


@pytest.mark.robot
def test_gate_rejection_and_closed_input(loopback_cell, tmp_path, monkeypatch, capsys):
    """A "n" at the gate logs the step rejected (not learned); input ending stops with exit 2."""
    run_dir = tmp_path / "run"
    monkeypatch.setattr(sys, "stdin", io.StringIO("n\n"))
    code = main(_real_argv(loopback_cell, run_dir, "--yes", "--max-records", "3"))
    assert code == 2
    assert "human gate" in capsys.readouterr().err
    records = [
        json.loads(line) for line in (run_dir / "steps.jsonl").read_text().splitlines()
    ]
    assert records[0]["status"] == "rejected" and not records[0]["counted"]
    assert len(records) == 1


def test_evaluate_never_inherits_yes(monkeypatch, tmp_path):
    """A run trained with --yes: `evaluate --world real` asks again unless --yes is given again."""
    import bagbot.real_world

    run_dir = tmp_path / "run"
    fast = ["--observer", "oracle", "--planning", "skip", "--steps-per-state", "1"]
    assert main(["train", *fast, "--run-dir", str(run_dir), "--json"]) == 0
    config_path = run_dir / "config.toml"
    config_path.write_text(config_path.read_text().replace("yes = false", "yes = true"))
    write_meta(run_dir)  # as if the run had started with that config
    seen = []

    class Stop(BagbotError):
        pass

    def capture(config=None, seed=0, **kwargs):
        seen.append(dict(config.real))
        raise Stop("captured")

    monkeypatch.setattr(bagbot.real_world, "make_real_world", capture)
    assert main(["evaluate", str(run_dir), "--world", "real"]) == 2
    assert main(["evaluate", str(run_dir), "--world", "real", "--yes"]) == 2
    assert [s["yes"] for s in seen] == [False, True]


@pytest.mark.slow  # librealsense takes about 15 s to find no device
def test_unplugged_realsense_exits_2_before_anything(tmp_path, capsys):
    """--camera realsense with no camera attached: one line naming the camera, exit 2, no run dir."""
    pytest.importorskip("pyrealsense2", exc_type=ImportError)
    cell = tmp_path / "cell.toml"
    cell.write_text(
        "[camera]\nT_base_camera = [[0.0, -1.0, 0.0, 0.55], [-1.0, 0.0, 0.0, 0.0],"
        " [0.0, 0.0, -1.0, 1.17], [0.0, 0.0, 0.0, 1.0]]\n"
    )
    run_dir = tmp_path / "run"
    argv = ["train", "--world", "real", "--camera", "realsense", "--host", "127.0.0.1"]
    argv += ["--port", "9", "--cell", str(cell), "--run-dir", str(run_dir)]
    assert main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "realsense" in err[0]
    assert not run_dir.exists()


@pytest.mark.robot
@pytest.mark.slow  # about 25 s of real-time loopback motion
def test_train_real_whole_schedule_over_loopback(loopback_cell, tmp_path, monkeypatch):
    """N=1 over all four stages: each set-up after a move finds the arm home again; run finishes."""
    run_dir = tmp_path / "run"
    monkeypatch.setattr(sys, "stdin", io.StringIO("y\n" * 8))
    assert main(_real_argv(loopback_cell, run_dir, "--yes", "--json")) == 0
    records = [
        json.loads(line) for line in (run_dir / "steps.jsonl").read_text().splitlines()
    ]
    assert len(records) == 4 and [r["stage"] for r in records] == [0, 1, 2, 3]
    assert sum(r["status"] == "executed" for r in records) >= 2
    assert (run_dir / "learner.json").exists() and (run_dir / "summary.json").exists()


@pytest.mark.robot
def test_gym_env_on_the_real_world_over_loopback(loopback_cell, tmp_path):
    """BaggingEnv with --world real is the same loop: perceive the frame, plan, move the loopback arm."""
    pytest.importorskip(
        "gymnasium", reason="the environment needs the [baselines] extra"
    )
    from bagbot.gym_env import BaggingEnv

    config = config_from_args(
        _train_args(_real_argv(loopback_cell, tmp_path / "run", "--yes")[1:])
    )
    env = BaggingEnv(config)
    try:
        obs, info = env.reset(options={"start_step": 1})
        assert info["state"] == "s0" and env.observation_space.contains(obs)
        assert env.action_masks().sum() == 81
        statuses = []
        for action in (40, 4):
            obs, reward, _, _, info = env.step(action)
            statuses.append(info["status"])
            assert env.observation_space.contains(obs) and np.isfinite(reward)
        assert "executed" in statuses, statuses
        assert loopback_cell["arm"].record.goals  # the arm really received goals
    finally:
        env.close()
