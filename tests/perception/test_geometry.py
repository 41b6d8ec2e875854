"""Camera geometry: intrinsics, transforms, projection, deprojection, the cell camera."""

import json
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from perception.errors import DepthHoleError, FrameShapeError
from perception.geometry import (
    CameraIntrinsics,
    CameraModel,
    CameraSettings,
    default_camera,
    deproject_pixels,
    invert_transform,
    make_transform,
    plane_depth_factor,
    project_points,
    rpy_to_matrix,
    table_points_from_pixels,
    transform_points,
    window_depths,
)
from plugins.errors import ConfigError, InvalidValueError

K = CameraIntrinsics(640, 480, 615.0, 615.0, 320.0, 240.0)


def test_intrinsics_json_round_trip(tmp_path):
    """to_json / from_json keep every field; coeffs are optional."""
    k = CameraIntrinsics(
        640, 480, 610.5, 611.25, 318.0, 242.5, coeffs=(0.1, 0, 0, 0, 0)
    )
    path = tmp_path / "k.json"
    k.to_json(path)
    back = CameraIntrinsics.from_json(path)
    assert back == k and back.coeffs == k.coeffs
    assert json.loads(k.to_json())["fx"] == 610.5


@pytest.mark.parametrize(
    ("data", "match"),
    [
        ({"width": 640, "height": 480, "fx": 615, "fy": 615, "ppx": 320}, "ppy"),
        (
            {"width": 640, "height": 480, "fx": -1, "fy": 615, "ppx": 320, "ppy": 240},
            "focal",
        ),
        ({"width": 0, "height": 480, "fx": 1, "fy": 1, "ppx": 0, "ppy": 0}, "width"),
        (
            {"width": 640, "height": 480, "fx": 1, "fy": 1, "ppx": 0, "ppy": 0, "k": 1},
            "unknown",
        ),
    ],
)
def test_intrinsics_errors(tmp_path, data, match):
    """Broken intrinsics JSON raises ConfigError naming the problem."""
    path = tmp_path / "k.json"
    path.write_text(json.dumps(data))
    with pytest.raises(ConfigError, match=match):
        CameraIntrinsics.from_json(path)


def test_intrinsics_file_errors(tmp_path):
    """Missing and non-JSON files are ConfigErrors."""
    with pytest.raises(ConfigError, match="not found"):
        CameraIntrinsics.from_json(tmp_path / "nope.json")
    (tmp_path / "bad.json").write_text("{")
    with pytest.raises(ConfigError, match="JSON"):
        CameraIntrinsics.from_json(tmp_path / "bad.json")


def test_transforms_compose_and_invert():
    """make/invert/transform agree; rpy matches the hand-built straight-down rotation."""
    R = rpy_to_matrix(math.pi, 0.0, -math.pi / 2)
    assert np.allclose(R, [[0, -1, 0], [-1, 0, 0], [0, 0, -1]], atol=1e-12)
    T = make_transform(R, [0.5, 0.1, 1.2])
    p = np.array([[0.1, 0.2, 0.3], [1, 2, 3]])
    assert np.allclose(transform_points(invert_transform(T), transform_points(T, p)), p)


def test_camera_model_rejects_non_rigid():
    """A scaled or malformed T_base_camera is refused."""
    with pytest.raises(InvalidValueError, match="rotation"):
        CameraModel(K, np.diag([2.0, 1, 1, 1]))
    with pytest.raises(InvalidValueError, match="4x4"):
        CameraModel(K, np.eye(3))


def test_default_camera_looks_down_over_the_bag_area():
    """The optical axis points down; the image centre sees (0.55, 0, 0); image up is +x."""
    cam = default_camera()
    assert np.allclose(cam.T_base_camera[:3, 2], [0, 0, -1])
    centre = table_points_from_pixels(np.array([[320, 240]]), cam, 0.0)[0]
    assert np.allclose(centre, [0.55, 0.0, 0.0])
    up = table_points_from_pixels(np.array([[320, 100]]), cam, 0.0)[0]
    assert up[0] > 0.55


def test_default_camera_sees_bag1_at_about_a_bmax():
    """A 35 cm x 35 cm bag on the table covers about 34 000 px (Bag 1's A_bmax)."""
    cam = default_camera()
    h = 0.175
    corners = np.array(
        [[0.55 - h, -h, 0], [0.55 + h, -h, 0], [0.55 + h, h, 0], [0.55 - h, h, 0]]
    )
    uv = project_points(corners, cam)
    x, y = uv[:, 0], uv[:, 1]
    area = abs(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1))) / 2
    assert 32000 < area < 36000


@settings(max_examples=50, deadline=None)
@given(
    x=st.floats(0.3, 0.8),
    y=st.floats(-0.3, 0.3),
    z=st.floats(0.0, 0.3),
)
def test_project_then_deproject_round_trip(x, y, z):
    """A base-frame point projected and deprojected with exact depth comes back."""
    cam = default_camera()
    p = np.array([[x, y, z]])
    uv = project_points(p, cam)
    depth = np.full((480, 640), np.float32(cam.base_to_camera(p)[0, 2]))
    back = deproject_pixels(uv, depth, cam, window=1)
    assert np.allclose(back, p, atol=2e-6 + 1e-6 * abs(depth[0, 0]))


def test_deproject_median_ignores_holes_and_outliers():
    """The window median skips zeros/NaN and a minority of outliers."""
    cam = default_camera()
    depth = np.full((480, 640), np.float32(1.0))
    depth[238:243, 318:323] = 0.0
    depth[240, 320] = np.nan
    depth[238:243, 318] = 1.0  # 5 valid samples left in the 5x5 window
    depth[239, 318] = 3.0  # one outlier
    z, ok = window_depths(np.array([[320, 240]]), depth, 5)
    assert ok[0] and z[0] == pytest.approx(1.0)
    point = deproject_pixels(np.array([[320, 240]]), depth, cam)
    assert point[0, 2] == pytest.approx(1.17 - 1.0, abs=1e-6)


def test_deproject_even_median():
    """With an even count of valid samples the median is the mean of the middle two."""
    depth = np.zeros((10, 10), np.float32)
    depth[5, 4], depth[5, 5], depth[5, 6], depth[4, 5] = 1.0, 2.0, 3.0, 4.0
    z, ok = window_depths(np.array([[5, 5]]), depth, 3)
    assert ok[0] and z[0] == pytest.approx(2.5)


def test_deproject_all_invalid_window_names_the_pixel():
    """A window with no valid depth raises DepthHoleError listing the pixel."""
    cam = default_camera()
    depth = np.full((480, 640), np.float32(1.0))
    depth[100:111, 200:211] = 0.0
    with pytest.raises(DepthHoleError, match=r"\(205, 105\)") as info:
        deproject_pixels(np.array([[205, 105], [400, 300]]), depth, cam)
    assert info.value.pixels_uv == [(205.0, 105.0)]


def test_deproject_checks_shapes_and_window():
    """Depth of the wrong size and even windows are refused."""
    cam = default_camera()
    with pytest.raises(FrameShapeError):
        deproject_pixels(np.array([[1, 1]]), np.ones((10, 10), np.float32), cam)
    with pytest.raises(InvalidValueError, match="window"):
        window_depths(np.array([[1, 1]]), np.ones((10, 10), np.float32), 4)


def test_project_behind_camera_is_an_error():
    """Points behind the optical centre cannot be projected."""
    with pytest.raises(InvalidValueError, match="in front"):
        project_points(np.array([[0.55, 0.0, 2.0]]), default_camera())


def test_plane_depth_factor_matches_deprojection():
    """Depth (h - c_z) * factor deprojects onto the plane z = h."""
    cam = default_camera()
    depth = (np.float32(0.05 - cam.position_m[2]) * plane_depth_factor(cam)).astype(
        np.float32
    )
    uv = np.array([[10, 10], [320, 240], [600, 450]])
    pts = deproject_pixels(uv, depth, cam, window=1)
    assert np.allclose(pts[:, 2], 0.05, atol=1e-5)


def test_camera_settings_from_toml(tmp_path):
    """A [camera] table sets pose and intrinsics; T_base_camera overrides rpy."""
    path = tmp_path / "cell.toml"
    path.write_text(
        "[camera]\nposition_m = [0.6, 0.1, 1.0]\nfx = 600\n"
        "rpy_rad = [3.141592653589793, 0.0, 0.0]\n"
    )
    s = CameraSettings.from_toml(path)
    cam = s.model()
    assert cam.intrinsics.fx == 600.0
    assert np.allclose(cam.position_m, [0.6, 0.1, 1.0])
    T = np.eye(4)
    T[:3, 3] = [1, 2, 3]
    path.write_text(f"[camera]\nT_base_camera = {T.tolist()}\n")
    assert np.allclose(CameraSettings.from_toml(path).model().T_base_camera, T)


@pytest.mark.parametrize(
    ("text", "match"),
    [
        ("[camera]\nfocal = 3\n", "unknown"),
        ("[camera]\nposition_m = [1, 2]\n", "3 values"),
        (
            "[camera]\nT_base_camera = [[2,0,0,0],[0,1,0,0],[0,0,1,0],[0,0,0,1]]\n",
            "rotation",
        ),
        ("[camera\n", "TOML"),
    ],
)
def test_camera_settings_errors(tmp_path, text, match):
    """Broken camera TOML raises ConfigError naming the key."""
    path = tmp_path / "cell.toml"
    path.write_text(text)
    with pytest.raises(ConfigError, match=match):
        CameraSettings.from_toml(path)


@settings(max_examples=100, deadline=None)
@given(
    roll=st.floats(-0.6, 0.6),
    pitch=st.floats(-0.6, 0.6),
    yaw=st.floats(-3.1, 3.1),
    cam_xyz=st.tuples(st.floats(0.2, 0.9), st.floats(-0.4, 0.4), st.floats(0.6, 1.8)),
    fx=st.floats(300, 1400),
    u=st.floats(0, 639),
    v=st.floats(0, 479),
    depth=st.floats(0.2, 3.0),
)
def test_deproject_then_project_round_trip_any_camera(
    roll, pitch, yaw, cam_xyz, fx, u, v, depth
):
    """For any camera pose and focal length: pixel + depth -> base point -> the same pixel and depth."""
    # Roll about pi looks down; the tilt and turn come on top of that.
    R = rpy_to_matrix(math.pi + roll, pitch, yaw)
    cam = CameraModel(
        CameraIntrinsics(640, 480, fx, fx * 1.01, 318.5, 241.0),
        make_transform(R, cam_xyz),
    )
    depth_img = np.full((480, 640), np.float32(depth))
    point = deproject_pixels(np.array([[u, v]]), depth_img, cam, window=1)
    assert np.allclose(project_points(point, cam), [[u, v]], atol=1e-6)
    assert cam.base_to_camera(point)[0, 2] == pytest.approx(float(np.float32(depth)))
    # The point lies on the pixel's ray: at the camera's distance along it.
    assert np.linalg.norm(point[0] - cam.position_m) >= float(np.float32(depth)) - 1e-9
