"""Hand-eye calibration (eye-to-hand) on synthetic poses and rendered ChArUco views with known truth."""

from __future__ import annotations

import numpy as np
import pytest
from charuco_render import render, rot, scene

from perception.geometry import CameraIntrinsics, CameraSettings, make_transform
from perception.handeye import (
    BoardNotFoundError,
    BoardSpec,
    HandEyeError,
    HandEyeSample,
    best_of_methods,
    detect_board,
    dump_toml,
    solve_eye_to_hand,
    update_cell_config,
)

pytestmark = pytest.mark.robot

INTR = CameraIntrinsics(1280, 720, 910.0, 910.0, 640.0, 360.0)


def angle_deg(Ra: np.ndarray, Rb: np.ndarray) -> float:
    return float(np.degrees(np.arccos(np.clip((np.trace(Ra.T @ Rb) - 1) / 2, -1, 1))))


@pytest.mark.parametrize("method", ["park", "horaud", "andreff", "daniilidis"])
def test_exact_poses_recover_the_camera(method):
    """Noise-free samples give the true camera pose and mount."""
    T_true, M_true, views = scene(10)
    result = solve_eye_to_hand([HandEyeSample(a, b) for a, b in views], method)
    assert np.allclose(result.T_base_camera, T_true, atol=1e-5)
    assert np.allclose(result.T_gripper_target, M_true, atol=1e-5)
    assert result.rms_m < 1e-6


def test_residual_exposes_a_wrong_solution():
    """OpenCV's Tsai solver fails on these eye-to-hand poses; its residual says so and best_of_methods drops it."""
    T_true, _, views = scene(10)
    samples = [HandEyeSample(a, b) for a, b in views]
    for method in ("tsai", "park", "horaud", "andreff", "daniilidis"):
        result = solve_eye_to_hand(samples, method)
        correct = np.allclose(result.T_base_camera, T_true, atol=1e-4)
        assert correct == (result.rms_m < 1e-4), method
    best = best_of_methods(samples)
    assert best.method != "tsai" and np.allclose(best.T_base_camera, T_true, atol=1e-5)


def test_noisy_poses_stay_within_millimetres():
    """0.5 mm / 0.1 deg noise on the detections: the camera is found within 3 mm / 0.3 deg."""
    rng = np.random.default_rng(3)
    T_true, _, views = scene(20, seed=1)
    samples = []
    for T_bg, T_ct in views:
        R_noise = (
            rot("x", rng.normal(0, 0.1))
            @ rot("y", rng.normal(0, 0.1))
            @ rot("z", rng.normal(0, 0.1))
        )
        noisy = make_transform(
            T_ct[:3, :3] @ R_noise, T_ct[:3, 3] + rng.normal(0, 0.0005, 3)
        )
        samples.append(HandEyeSample(T_bg, noisy))
    result = best_of_methods(samples)
    assert np.linalg.norm(result.T_base_camera[:3, 3] - T_true[:3, 3]) < 0.003
    assert angle_deg(result.T_base_camera[:3, :3], T_true[:3, :3]) < 0.3
    assert 0.0002 < result.rms_m < 0.005
    assert set(result.extra["all_methods"]) == {
        "tsai",
        "park",
        "horaud",
        "andreff",
        "daniilidis",
    }


def test_rendered_charuco_views_recover_the_camera():
    """Rendered ChArUco images -> detection + PnP -> hand-eye: within 5 mm and 0.5 deg of the truth."""
    spec = BoardSpec()
    T_true, _, views = scene(10, seed=2)
    samples = []
    for T_bg, T_ct in views:
        det = detect_board(render(spec, INTR, T_ct), INTR, spec)
        assert det.n_corners >= 20 and det.reprojection_px < 1.0
        samples.append(HandEyeSample(T_bg, det.T_camera_target))
    result = solve_eye_to_hand(samples, "park")
    assert np.linalg.norm(result.T_base_camera[:3, 3] - T_true[:3, 3]) < 0.005
    assert angle_deg(result.T_base_camera[:3, :3], T_true[:3, :3]) < 0.5
    assert result.rms_m < 0.005


def test_blank_image_is_a_clear_error():
    """No board in view: BoardNotFoundError naming the corner count."""
    with pytest.raises(
        BoardNotFoundError, match="found 0 ChArUco corners, need at least 6"
    ):
        detect_board(np.full((720, 1280), 128, np.uint8), INTR)


def test_too_few_or_degenerate_poses_are_refused():
    """Fewer than 3 poses, or poses without rotation, are HandEyeErrors."""
    _, _, views = scene(5)
    with pytest.raises(HandEyeError, match="at least 3 poses"):
        solve_eye_to_hand([HandEyeSample(a, b) for a, b in views[:2]])
    same = [
        HandEyeSample(
            make_transform(np.eye(3), np.array([0.5, 0.0, 0.3 + 0.01 * k])), views[0][1]
        )
        for k in range(4)
    ]
    with pytest.raises(HandEyeError, match="orientations differ"):
        solve_eye_to_hand(same)


def test_cell_config_round_trips_into_camera_settings(tmp_path):
    """The written [camera] table loads as CameraSettings with the solved transform; other tables stay."""
    _, _, views = scene(8)
    result = solve_eye_to_hand([HandEyeSample(a, b) for a, b in views])
    data = update_cell_config(
        {"cell": {"speed_scale": 0.3}, "camera": {"position_m": [0, 0, 1]}},
        result,
        INTR,
        BoardSpec(),
    )
    path = tmp_path / "cell.toml"
    path.write_text(dump_toml(data))
    cam = CameraSettings.from_toml(path)
    assert np.allclose(cam.transform(), result.T_base_camera, atol=1e-12)
    assert cam.intrinsics == INTR
    import tomllib

    back = tomllib.loads(path.read_text())
    assert back["cell"] == {"speed_scale": 0.3}
    assert back["calibration"]["samples"] == 8
