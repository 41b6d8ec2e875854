"""The real world's start check: the table the camera measures against the cell's table_z_m.

The arm is the loopback rosbridge peer, the gripper the pymodbus Robotiq
stand-in, the camera the ``files`` source holding a rendered frame of a table
of known height and tilt (and, where pyrealsense2 loads, the RealSense source
on an ``rs.software_device``).
"""

from __future__ import annotations

import cv2
import numpy as np
import pytest

pytest.importorskip("roslibpy")
pytest.importorskip("pymodbus")

from robotiq_sim import RobotiqModbusServer, SimulatedRobotiq

from bagbot.cli.main import main
from bagbot.real_world import make_real_world
from bagbot.registry import load
from bagbot.run_dir import write_meta
from bagbot.table_check import TableMismatchError, TableNotMeasuredError
from perception import synthetic
from perception.cameras.files import save_frame
from perception.geometry import CameraModel, default_camera
from perception.intrinsics import CameraIntrinsics
from perception.render import render_scene
from perception.table_plane import camera_over_table

pytestmark = pytest.mark.robot

CAM = default_camera()
TIMEOUTS = """
[driver]
connect_timeout_s = 1.0
first_state_timeout_s = 1.0
stale_state_s = 0.5

[gripper]
activation_timeout_s = 5.0
poll_period_s = 0.01
"""


def cell_toml(tmp_path, table_z_m: float, extra: str = "") -> str:
    """A calibrated cell config saying the table is at ``table_z_m``."""
    floor = min(0.0, table_z_m)
    path = tmp_path / f"cell_{table_z_m:+.4f}.toml"
    path.write_text(
        f"[cell]\ntable_z_m = {table_z_m}\nworkspace_min_m = [0.25, -0.45, {max(floor, table_z_m)}]\n"
        f"{extra}\n[camera]\nT_base_camera = {CAM.T_base_camera.tolist()}\n{TIMEOUTS}"
    )
    return str(path)


def table_frame(tmp_path, height_m: float, tilt_deg: float = 0.0, camera=CAM):
    """A rendered, noisy frame of an opened bag on a table at ``height_m``; its files."""
    scene = synthetic.opened_scene(center=(0.0, 0.0))
    scene.cube_center_m = (0.0, 0.3)
    frame = render_scene(
        scene,
        camera_over_table(camera, height_m, tilt_deg, 20.0),
        noise_std_m=0.002,
        rng=np.random.default_rng(3),
    )
    return save_frame(frame, tmp_path / f"frame_{height_m:+.4f}_{tilt_deg:g}")


@pytest.fixture
def gripper_server():
    server = RobotiqModbusServer(SimulatedRobotiq("3f", object_at=200)).start()
    yield server
    server.stop()


def world(arm, grip, cell, files, **kw):
    options = {"color": str(files["color"])}
    if "depth" in files:
        options["depth"] = str(files["depth"])
    return make_real_world(
        camera="files",
        camera_options=options,
        host="127.0.0.1",
        port=arm.port,
        gripper="robotiq",
        gripper_port=f"tcp://127.0.0.1:{grip.port}",
        cell_config=cell,
        plugins=load(autoload=False),
        yes=True,
        **kw,
    )


def test_mismatched_cell_is_refused_before_the_arm(rosbridge, gripper_server, tmp_path):
    """Table 12 mm above the cell's: TableMismatchError with both heights; arm and gripper untouched."""
    arm = rosbridge()
    with pytest.raises(TableMismatchError) as info:
        world(
            arm, gripper_server, cell_toml(tmp_path, 0.0), table_frame(tmp_path, 0.012)
        )
    err = info.value
    assert err.cell_z_m == 0.0 and abs(err.measured_z_m - 0.012) < 0.001
    text = str(err)
    assert "table_z_m = 0.0000 m" in text and "measures 0.012" in text
    assert "--accept-table-mismatch" in text and "\n" not in text
    assert arm.record.connections == 0 and not gripper_server.gripper.writes


def test_matching_cell_starts(rosbridge, gripper_server, tmp_path):
    """The cell written for the table's real height (within 3 mm): the world starts and runs a reset."""
    arm = rosbridge()
    w = world(
        arm, gripper_server, cell_toml(tmp_path, 0.0105), table_frame(tmp_path, 0.012)
    )
    try:
        w.reset()
        check = w.info()["table_check"]
    finally:
        w.close()
    assert check["ok"] and abs(check["difference_mm"] - 1.5) < 1.0
    assert arm.record.connections == 1


def test_the_flag_starts_a_mismatched_cell(rosbridge, gripper_server, tmp_path):
    """accept_table_mismatch: the same mismatch starts, the check is kept as not ok."""
    arm = rosbridge()
    w = world(
        arm,
        gripper_server,
        cell_toml(tmp_path, 0.0),
        table_frame(tmp_path, 0.012),
        accept_table_mismatch=True,
    )
    try:
        assert w.table_check is not None and not w.table_check.ok
        assert abs(w.table_check.difference_m - 0.012) < 0.001
    finally:
        w.close()
    assert arm.record.connections == 1


def test_a_tilted_table_is_refused(rosbridge, gripper_server, tmp_path):
    """Right height at the centre but tilted 1 deg (tolerance 0.3): refused, the tilt named."""
    arm = rosbridge()
    with pytest.raises(
        TableMismatchError, match=r"tilt 1\.0\d deg, tolerance 0\.3 deg"
    ):
        world(
            arm,
            gripper_server,
            cell_toml(tmp_path, 0.0),
            table_frame(tmp_path, 0.0, 1.0),
        )
    assert arm.record.connections == 0


def test_tolerances_are_cell_settings(rosbridge, gripper_server, tmp_path):
    """table_tolerance_m = 0.015 in [cell]: the 12 mm difference is accepted without the flag."""
    arm = rosbridge()
    cell = cell_toml(tmp_path, 0.0, "table_tolerance_m = 0.015")
    w = world(arm, gripper_server, cell, table_frame(tmp_path, 0.012))
    try:
        assert w.table_check.ok
    finally:
        w.close()


def test_colour_only_camera_is_refused_unless_accepted(
    rosbridge, gripper_server, tmp_path
):
    """No depth: TableNotMeasuredError naming the flag; with the flag the world starts."""
    arm = rosbridge()
    files = {"color": table_frame(tmp_path, 0.0)["color"]}
    cell = cell_toml(tmp_path, 0.0)
    with pytest.raises(
        TableNotMeasuredError, match=r"no depth.*--accept-table-mismatch"
    ):
        world(arm, gripper_server, cell, files)
    assert arm.record.connections == 0
    w = world(arm, gripper_server, cell, files, accept_table_mismatch=True)
    w.close()
    assert w.table_check is None and arm.record.connections == 1


def train_argv(arm, grip, cell, files, run_dir, *extra):
    return [
        "train",
        "--world=real",
        "--camera=files",
        f"--camera-file={files['color']}",
        f"--depth-file={files['depth']}",
        "--host=127.0.0.1",
        f"--port={arm.port}",
        f"--gripper-port=tcp://127.0.0.1:{grip.port}",
        f"--cell={cell}",
        "--steps-per-state=1",
        f"--run-dir={run_dir}",
        *extra,
    ]


def test_train_refuses_in_one_line(rosbridge, gripper_server, tmp_path, capsys):
    """`train --world real` on a mismatched cell: exit 2, one line with both heights and the flag, no run dir."""
    arm = rosbridge()
    run_dir = tmp_path / "run"
    argv = train_argv(
        arm,
        gripper_server,
        cell_toml(tmp_path, 0.0),
        table_frame(tmp_path, -0.009),
        run_dir,
    )
    assert main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1, err
    assert "table_z_m = 0.0000 m" in err[0] and "measures -0.009" in err[0]
    assert "--accept-table-mismatch" in err[0]
    assert not run_dir.exists() and arm.record.connections == 0


def test_the_flag_reaches_the_world_and_is_not_carried_over(monkeypatch, tmp_path):
    """--accept-table-mismatch lands in config.real; a resume or evaluate must say it again."""
    import bagbot.real_world
    from bagbot.resume import OPERATOR_SETTINGS

    seen = {}

    def capture(config=None, seed=0, **kwargs):
        seen["real"] = dict(config.real)
        raise TableNotMeasuredError("captured")

    monkeypatch.setattr(bagbot.real_world, "make_real_world", capture)
    argv = ["train", "--world=real", f"--run-dir={tmp_path / 'r'}"]
    assert main([*argv, "--accept-table-mismatch"]) == 2
    assert seen["real"]["accept_table_mismatch"] is True
    assert main(argv) == 2
    assert seen["real"]["accept_table_mismatch"] is False
    assert ("real", "accept_table_mismatch") in OPERATOR_SETTINGS


def test_realsense_software_device_is_checked(rosbridge, gripper_server, tmp_path):
    """The RealSense source on rs.software_device: a 2 cm mismatch refused, the right cell starts."""
    pytest.importorskip("pyrealsense2", exc_type=ImportError)
    from realsense_rig import F, H, SoftwareCameraRig, W

    from perception.cameras.realsense import RealSenseCamera

    small = CameraModel(CameraIntrinsics(W, H, F, F, W / 2, H / 2), CAM.T_base_camera)
    files = table_frame(tmp_path, 0.02, camera=small)
    depth_mm = cv2.imread(str(files["depth"]), cv2.IMREAD_UNCHANGED)
    color = cv2.imread(str(files["color"]), cv2.IMREAD_COLOR)
    arm = rosbridge()
    outcomes = []
    for table_z_m in (0.0, 0.02):
        rig = SoftwareCameraRig()
        try:
            for _ in range(3):  # the syncer may need a pair or two before it emits
                rig.push(depth_mm, color)
            kwargs = dict(
                camera_source=RealSenseCamera.from_software_device(
                    rig.device, rig.syncer, timeout_ms=300
                ),
                host="127.0.0.1",
                port=arm.port,
                gripper=None,
                cell_config=cell_toml(tmp_path, table_z_m),
                plugins=load(autoload=False),
                yes=True,
            )
            try:
                w = make_real_world(**kwargs)
            except TableMismatchError as exc:
                outcomes.append(("refused", exc.measured_z_m))
            else:
                outcomes.append(("started", w.table_check.measured_z_m))
                w.close()
        finally:
            rig.close()
    assert [o[0] for o in outcomes] == ["refused", "started"]
    assert all(abs(z - 0.02) < 0.002 for _, z in outcomes)


def _capture_real(monkeypatch):
    """Replace the real world's factory by one that records config.real and stops."""
    import bagbot.real_world

    seen = []

    def capture(config=None, seed=0, **kwargs):
        seen.append(dict(config.real))
        raise TableNotMeasuredError("captured")

    monkeypatch.setattr(bagbot.real_world, "make_real_world", capture)
    return seen


def _trained_with_the_flag(tmp_path, *train_flags):
    """A sim run whose saved config says world real with the flag set (as if trained so)."""
    run_dir = tmp_path / "run"
    fast = ["--observer", "oracle", "--planning", "skip", "--steps-per-state", "1"]
    argv = ["train", *fast, "--run-dir", str(run_dir), "--json", *train_flags]
    assert main(argv) == 0
    path = run_dir / "config.toml"
    text = path.read_text()
    assert "accept_table_mismatch = false" in text
    path.write_text(
        text.replace("accept_table_mismatch = false", "accept_table_mismatch = true")
    )
    write_meta(run_dir)  # as if the run had started with that config
    return run_dir


def test_evaluate_never_inherits_the_flag(monkeypatch, tmp_path):
    """A run saved with the flag: `evaluate --world real` checks the table unless it is given again."""
    run_dir = _trained_with_the_flag(tmp_path)
    seen = _capture_real(monkeypatch)
    assert main(["evaluate", str(run_dir), "--world", "real"]) == 2
    assert (
        main(["evaluate", str(run_dir), "--world", "real", "--accept-table-mismatch"])
        == 2
    )
    assert [s["accept_table_mismatch"] for s in seen] == [False, True]


def test_resume_never_inherits_the_flag(monkeypatch, tmp_path):
    """A killed real run saved with the flag: `train --resume` checks the table unless it is given again."""
    run_dir = _trained_with_the_flag(tmp_path, "--max-records", "1")
    path = run_dir / "config.toml"
    path.write_text(path.read_text().replace('world = "sim"', 'world = "real"'))
    write_meta(run_dir)
    seen = _capture_real(monkeypatch)
    assert main(["train", "--resume", str(run_dir)]) == 2
    assert main(["train", "--resume", str(run_dir), "--accept-table-mismatch"]) == 2
    assert [s["accept_table_mismatch"] for s in seen] == [False, True]
