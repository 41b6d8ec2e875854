"""Where the object is: the centre of its top face, from the red blob's depth pixels.

The red blob an overhead camera sees of a cube off the optical axis holds its
top face and the side faces that look toward the camera. Its pixel centroid
is therefore pulled toward the image centre (about 8 mm for the 5 cm cube at
the cell's camera, measured in the physics world), and a PICK aimed there
closes off-centre. With depth, every blob pixel is deprojected to the base
frame; the pixels within ``band_m`` of the blob's highest point are the top
face, and the object point is their centre: x, y their mean, z their median.
"""

from __future__ import annotations

import cv2
import numpy as np

from perception.geometry import CameraModel, deproject_to_camera, valid_depth

#: Fewest top-face pixels taken as a face; fewer falls back to the blob's centroid.
MIN_TOP_PIXELS = 5
#: Quantile of the blob's heights taken as its top (robust to a stray pixel).
TOP_QUANTILE = 0.95


def top_face_point(
    contour_px: np.ndarray,
    depth_m: np.ndarray,
    camera: CameraModel,
    band_m: float,
    mask: np.ndarray | None = None,
    offset_px: tuple[int, int] = (0, 0),
) -> tuple[tuple[float, float], np.ndarray] | None:
    """The top face's centre of the blob inside ``contour_px``, or None.

    Args:
        contour_px: (K, 2) the blob's outline, full-frame pixels (u, v).
        depth_m: (H, W) depth along the optical axis, metres (0 or NaN: none).
        camera: Intrinsics and pose that deproject the frame.
        band_m: Height below the blob's top still counted as its top face, metres.
        mask: (h, w) the object's colour mask (nonzero: its colour), whose
            top-left pixel is ``offset_px`` (u, v) in the frame. Only those
            pixels of the outline count, so a finger or a fold of cloth lying
            over the object (a hole in its blob) is not taken for its top.
        offset_px: (u, v) of the mask's top-left pixel in the frame (the ROI's corner).

    Returns:
        ((u, v) the top face pixels' mean, (3,) its base-frame centre, metres),
        or None when fewer than :data:`MIN_TOP_PIXELS` blob pixels have depth.
    """
    h, w = depth_m.shape
    inside = np.zeros((h, w), np.uint8)
    outline = [np.asarray(contour_px, np.int32).reshape(-1, 1, 2)]
    cv2.drawContours(inside, outline, 0, 1, -1)
    if mask is not None:
        ox, oy = (int(v) for v in offset_px)
        part = np.asarray(mask)[: max(0, h - oy), : max(0, w - ox)] > 0
        colour = np.zeros((h, w), np.uint8)
        colour[oy : oy + part.shape[0], ox : ox + part.shape[1]] = part
        inside &= colour
    rows, cols = np.nonzero(inside)
    z = depth_m[rows, cols].astype(float)
    ok = valid_depth(z)
    if ok.sum() < MIN_TOP_PIXELS:
        return None
    uv = np.stack([cols[ok], rows[ok]], axis=1).astype(float)
    xyz = camera.camera_to_base(deproject_to_camera(uv, z[ok], camera.intrinsics))
    top = np.quantile(xyz[:, 2], TOP_QUANTILE)
    face = xyz[:, 2] >= top - band_m
    if face.sum() < MIN_TOP_PIXELS:
        return None
    centre = np.array(
        [xyz[face, 0].mean(), xyz[face, 1].mean(), float(np.median(xyz[face, 2]))]
    )
    u, v = uv[face].mean(axis=0)
    return (float(u), float(v)), centre
