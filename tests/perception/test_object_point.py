"""The object's pose point is the centre of its top face, not its blob's centroid."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from perception.geometry import CameraModel, default_camera, deproject_to_camera
from perception.object_point import top_face_point

CAM = default_camera()


def box_depth(
    camera: CameraModel, centre_xy_m: tuple[float, float], size_m: float
) -> tuple[np.ndarray, np.ndarray]:
    """Ray-cast an upright cube on the table (z = 0): (H, W) depth, m, and its (H, W) mask."""
    k = camera.intrinsics
    u, v = np.meshgrid(np.arange(k.width), np.arange(k.height))
    rays_c = np.stack(
        [(u - k.ppx) / k.fx, (v - k.ppy) / k.fy, np.ones_like(u, float)], axis=-1
    )
    T = np.asarray(camera.T_base_camera)
    origin, rays = T[:3, 3], rays_c @ T[:3, :3].T  # t along a ray is its depth
    lo = np.array([centre_xy_m[0] - size_m / 2, centre_xy_m[1] - size_m / 2, 0.0])
    hi = lo + size_m
    with np.errstate(divide="ignore", invalid="ignore"):
        t1, t2 = (lo - origin) / rays, (hi - origin) / rays
    near = np.nanmax(np.minimum(t1, t2), axis=-1)
    far = np.nanmin(np.maximum(t1, t2), axis=-1)
    hit = (near <= far) & (near > 0)
    table = -origin[2] / rays[..., 2]
    return np.where(hit, near, table).astype(np.float32), hit


def outline_of(hit: np.ndarray) -> np.ndarray:
    """(K, 2) outline of the largest blob of the (H, W) mask, pixels (u, v)."""
    contours, _ = cv2.findContours(
        hit.astype(np.uint8), cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE
    )
    return max(contours, key=cv2.contourArea).reshape(-1, 2)


def test_the_top_face_is_found_off_the_optical_axis() -> None:
    """A 5 cm cube 0.33 m off the axis: its top centre within 2 mm; the blob centroid over 4 mm off."""
    centre, size = (0.55, -0.33), 0.05
    depth, hit = box_depth(CAM, centre, size)
    outline = outline_of(hit)
    found = top_face_point(outline, depth, CAM, band_m=0.005)
    assert found is not None
    top = np.array([*centre, size])
    assert np.linalg.norm(found[1] - top) < 2e-3, found[1] - top
    rows, cols = np.nonzero(hit)  # what the blob's centroid gives
    uv = np.array([[cols.mean(), rows.mean()]])
    z = depth[round(uv[0, 1]), round(uv[0, 0])]
    centroid = CAM.camera_to_base(
        deproject_to_camera(uv, np.array([z]), CAM.intrinsics)
    )
    assert np.linalg.norm(centroid[0, :2] - top[:2]) > 4e-3


@pytest.mark.parametrize("hole", ["all", "most"])
def test_a_blob_without_depth_gives_none(hole: str) -> None:
    """Fewer than five blob pixels with depth: None (the caller falls back to the centroid)."""
    depth, hit = box_depth(CAM, (0.55, -0.2), 0.05)
    rows, cols = np.nonzero(hit)
    keep = 0 if hole == "all" else 4
    depth[rows[keep:], cols[keep:]] = 0.0
    outline = outline_of(hit)
    assert top_face_point(outline, depth, CAM, band_m=0.005) is None


def test_a_hole_in_the_blob_is_not_its_top() -> None:
    """A finger lying over the cube (higher, not red): the top face is still the cube's."""
    centre, size = (0.55, -0.33), 0.05
    depth, hit = box_depth(CAM, centre, size)
    outline = outline_of(hit)
    rows, cols = np.nonzero(hit)
    r0, c0 = int(np.median(rows)), int(np.median(cols))
    finger = (slice(r0 - 3, r0 + 3), slice(c0 - 12, c0 + 12))
    depth[finger] -= 0.03  # 3 cm above the cube's top, inside its outline
    colour = hit.copy()
    colour[finger] = False  # not the cube's colour
    x0, y0 = 40, 30  # the colour mask of an ROI whose corner is (40, 30)
    roi = colour[y0:, x0:].astype(np.uint8) * 255
    found = top_face_point(outline, depth, CAM, 0.005, mask=roi, offset_px=(x0, y0))
    assert found is not None
    assert np.linalg.norm(found[1] - np.array([*centre, size])) < 2e-3, found[1]
    unmasked = top_face_point(outline, depth, CAM, 0.005)
    assert unmasked is not None and unmasked[1][2] > size + 0.02  # took the finger
