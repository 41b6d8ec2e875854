"""Draw what the perceiver saw on the colour image: masks, contours, the
opening polygon, P_s (red) and D_s (blue) points, the object and the state.
"""

from __future__ import annotations

import cv2
import numpy as np

from perception.pipeline import Analysis

_BAG_TINT = (255, 160, 0)  # BGR: blue-ish tint over the bag mask
_LABEL_TINT = (0, 255, 255)
_CUBE_TINT = (255, 0, 255)


BGR = tuple[int, int, int]


def _tint(
    image: np.ndarray,
    mask: np.ndarray,
    offset: tuple[int, int],
    colour: BGR,
    alpha: float,
) -> None:
    """Blend ``colour`` into ``image`` where the ROI ``mask`` (at ``offset``) is set."""
    x, y = offset
    h, w = mask.shape
    view = image[y : y + h, x : x + w]
    sel = mask > 0
    view[sel] = ((1 - alpha) * view[sel] + alpha * np.array(colour)).astype(np.uint8)


def _outline(image: np.ndarray, points_px: np.ndarray | None, colour: BGR) -> None:
    """A closed 2 px polyline through (K, 2) pixel points (nothing for None or < 2)."""
    if points_px is None or len(points_px) < 2:
        return
    pts = np.rint(np.asarray(points_px, float)).astype(np.int32).reshape(-1, 1, 2)
    cv2.polylines(image, [pts], True, colour, 2)


def draw_overlay(color_bgr: np.ndarray, analysis: Analysis) -> np.ndarray:
    """A copy of ``color_bgr`` with the analysis drawn on it."""
    out = color_bgr.copy()
    seg = analysis.segmentation
    obs = analysis.observation
    _tint(out, seg.bag_mask, seg.offset_px, _BAG_TINT, 0.25)
    _tint(out, seg.label_mask, seg.offset_px, _LABEL_TINT, 0.5)
    _tint(out, seg.cube_mask, seg.offset_px, _CUBE_TINT, 0.5)
    _outline(out, seg.bag_contour_px, (255, 128, 0))
    _outline(out, seg.cube_contour_px, (255, 0, 255))
    if len(analysis.opening_polygon_px) >= 3:
        _outline(out, analysis.opening_polygon_px, (0, 200, 255))
    for u, v in seg.label_centroids_px:
        cv2.drawMarker(out, (round(u), round(v)), (0, 128, 0), cv2.MARKER_CROSS, 8, 1)
    for k, p in enumerate(obs.complementary_points):
        u, v = (round(c) for c in p.pixel_uv)
        cv2.circle(out, (u, v), 4, (255, 0, 0), -1)
        if p.label in ("lift", "carry") and k == 0:
            cv2.putText(
                out,
                p.label,
                (u + 6, v - 6),
                cv2.FONT_HERSHEY_SIMPLEX,
                0.4,
                (255, 0, 0),
                1,
            )
    if obs.object_point is not None:  # under P_s: in s2 the object is P_s2
        u, v = (round(c) for c in obs.object_point.pixel_uv)
        cv2.drawMarker(out, (u, v), (0, 255, 255), cv2.MARKER_TILTED_CROSS, 12, 2)
    for p in obs.primary_points:
        u, v = (round(c) for c in p.pixel_uv)
        cv2.circle(out, (u, v), 3, (0, 0, 255), -1)
        cv2.circle(out, (u, v), 4, (255, 255, 255), 1)
    text = (
        f"{obs.state.label} {obs.state.name}  bag {obs.bag_area_px:.0f}  "
        f"opening {obs.opening_area_px:.0f}  cube {obs.cube_area_px:.0f} px"
    )
    cv2.rectangle(out, (0, 0), (out.shape[1], 22), (40, 40, 40), -1)
    cv2.putText(
        out,
        text,
        (6, 16),
        cv2.FONT_HERSHEY_SIMPLEX,
        0.5,
        (255, 255, 255),
        1,
        cv2.LINE_AA,
    )
    rule = str(obs.extras.get("rule", ""))
    cv2.putText(
        out,
        rule,
        (6, out.shape[0] - 8),
        cv2.FONT_HERSHEY_SIMPLEX,
        0.45,
        (200, 200, 200),
        1,
        cv2.LINE_AA,
    )
    return out
