"""``bagbot calibrate`` on rendered ChArUco views: from a directory, and collected with the (simulated) arm."""

from __future__ import annotations

import json
import tomllib

import cv2
import numpy as np
import pytest
from charuco_render import render, rot, scene

from bagbot.cli.main import main
from perception.geometry import (
    CameraIntrinsics,
    CameraSettings,
    invert_transform,
    make_transform,
)
from perception.handeye import BoardSpec

pytestmark = pytest.mark.robot

INTR = CameraIntrinsics(1280, 720, 910.0, 910.0, 640.0, 360.0)


def angle_deg(Ra, Rb) -> float:
    return float(np.degrees(np.arccos(np.clip((np.trace(Ra.T @ Rb) - 1) / 2, -1, 1))))


def test_calibrate_from_directory_writes_the_camera(tmp_path, capsys):
    """Rendered views + flange poses -> [camera] T_base_camera within 5 mm / 0.5 deg; a blank image is skipped."""
    T_true, _, views = scene(10, seed=4)
    samples = []
    for k, (T_bg, T_ct) in enumerate(views):
        cv2.imwrite(str(tmp_path / f"{k:03d}.png"), render(BoardSpec(), INTR, T_ct))
        samples.append({"image": f"{k:03d}.png", "T_base_gripper": T_bg.tolist()})
    cv2.imwrite(str(tmp_path / "blank.png"), np.full((720, 1280), 90, np.uint8))
    samples.append({"image": "blank.png", "T_base_gripper": np.eye(4).tolist()})
    (tmp_path / "samples.json").write_text(
        json.dumps({"intrinsics": INTR.to_dict(), "samples": samples})
    )
    cell = tmp_path / "cell.toml"
    cell.write_text("[cell]\nspeed_scale = 0.4\n")
    assert main(["calibrate", "--dir", str(tmp_path), "--cell-config", str(cell)]) == 0
    out = capsys.readouterr().out
    assert "skipped: sample 10 (blank.png): found 0 ChArUco corners" in out
    assert "10 samples; residual rms" in out
    cam = CameraSettings.from_toml(cell)
    assert np.linalg.norm(cam.transform()[:3, 3] - T_true[:3, 3]) < 0.005
    assert angle_deg(cam.transform()[:3, :3], T_true[:3, :3]) < 0.5
    assert tomllib.loads(cell.read_text())["cell"] == {"speed_scale": 0.4}


def test_calibrate_needs_samples(tmp_path, capsys):
    """An empty directory is a one-line error, exit 2."""
    assert (
        main(
            [
                "calibrate",
                "--dir",
                str(tmp_path),
                "--cell-config",
                str(tmp_path / "c.toml"),
            ]
        )
        == 2
    )
    assert "samples.json" in capsys.readouterr().err


def test_calibrate_collects_with_the_arm(rosbridge, tmp_path, capsys):
    """--collect: checked joint moves to each pose, a frame per pose, FK flange poses, then the solve."""
    pytest.importorskip("roslibpy")
    from motion.model import RobotModel

    model = RobotModel.load()
    T_true = make_transform(rot("z", -90) @ rot("x", 180), np.array([0.55, 0.02, 1.15]))
    mount = make_transform(np.eye(3), np.array([-0.14, -0.10, -0.10]))
    offsets = np.array(
        [
            [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
            [0.2, 0.0, 0.0, 0.0, 0.3, 0.0, 0.4],
            [-0.2, 0.05, 0.0, 0.0, -0.3, 0.2, -0.4],
            [0.1, -0.05, 0.2, 0.0, 0.0, -0.2, 0.6],
            [-0.1, 0.0, -0.2, 0.1, 0.2, 0.2, -0.6],
            [0.0, 0.05, 0.1, -0.1, -0.2, -0.2, 0.2],
        ]
    )
    poses = [model.home_q + d for d in offsets]
    shots = tmp_path / "shots"
    shots.mkdir()
    for k, q in enumerate(poses):
        T_ct = invert_transform(T_true) @ model.flange_pose(q) @ mount
        cv2.imwrite(
            str(shots / f"{k:03d}.png"),
            cv2.cvtColor(render(BoardSpec(), INTR, T_ct), cv2.COLOR_GRAY2BGR),
        )
    (shots / "intrinsics.json").write_text(INTR.to_json())
    poses_file = tmp_path / "poses.toml"
    poses_file.write_text(
        "".join(f"[[pose]]\nq_rad = {list(map(float, q))}\n\n" for q in poses)
    )
    cell = tmp_path / "cell.toml"
    # the poses (home + offsets) suit a short tool: with the 3-Finger (the default
    # gripper) two of them bring finger A 1.3 cm below the table margin, which the
    # plan check refuses; the 2F-85 keeps 6 cm or more everywhere
    cell.write_text('[cell]\nspeed_scale = 1.0\naccel_scale = 1.0\ngripper = "2f85"\n')
    server = rosbridge()
    code = main(
        [
            "calibrate",
            "--collect",
            str(poses_file),
            "--dir",
            str(tmp_path / "run"),
            "--host",
            "127.0.0.1",
            "--port",
            str(server.port),
            "--camera",
            "files",
            "--camera-option",
            f"color={shots}/0*.png",
            "--camera-option",
            f"intrinsics={shots}/intrinsics.json",
            "--settle",
            "0.01",
            "--cell-config",
            str(cell),
            "--yes",
        ]
    )
    cap = capsys.readouterr()
    out = cap.out
    assert code == 0, out + cap.err
    assert (
        len(server.record.goals) == 5
        and [s for _, s in server.record.results] == [4] * 5
    )
    cam = CameraSettings.from_toml(cell)
    assert np.linalg.norm(cam.transform()[:3, 3] - T_true[:3, 3]) < 0.005
    assert angle_deg(cam.transform()[:3, :3], T_true[:3, :3]) < 0.5
    assert (
        json.loads((tmp_path / "run" / "samples.json").read_text())["samples"][5][
            "image"
        ]
        == "005.png"
    )
