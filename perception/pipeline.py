"""The perceiver: one RGB-D frame -> task state, areas and afforded pose points.

Steps: segment (segmentation.py) -> opening area from the label centroids
(opening.py, Algorithm 2 or polygon) -> state (classifier.py, Eq. 1 plus the
added rules) -> the state's P_s and D_s in pixels (grids.py) -> base-frame
positions by deprojecting with the depth image (geometry.py). The result is a
:class:`plugins.Observation`. The settings live in ``perception.settings``.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass

import cv2
import numpy as np

from perception.classifier import Classification, Measurements, Thresholds, classify
from perception.errors import DepthHoleError, FrameSizeMismatchError, NoBagInViewError
from perception.frames import RGBDFrame
from perception.geometry import CameraModel, deproject_to_camera, window_depths
from perception.grids import (
    anchored_corners,
    corners_facing,
    drag_targets,
    edge_points,
    ordered_corners,
    pull_inside,
    quad_grid,
)
from perception.metric import PAPER_PX_PER_M2, nominal_px_per_m2, table_px_per_m2
from perception.object_point import top_face_point
from perception.opening import (
    label_size_px,
    opening_area,
    opening_width_px,
    order_by_angle,
)
from perception.profiles import BAG1, BagProfile
from perception.segmentation import Segmentation, segment
from perception.settings import DEFAULT_LIFT_HEIGHTS_M, PerceptionSettings
from plugins.errors import InvalidValueError
from plugins.observation import Observation, PosePoint
from plugins.states import TaskState

# Re-exported: the settings are imported from here by the application and tests.
__all__ = [
    "DEFAULT_LIFT_HEIGHTS_M",
    "Analysis",
    "Perceiver",
    "PerceptionSettings",
]

log = logging.getLogger(__name__)


@dataclass
class Analysis:
    """Everything the perceiver worked out for one frame (the overlay draws it)."""

    segmentation: Segmentation
    opening_polygon_px: np.ndarray
    classification: Classification
    observation: Observation


def _point_in(
    polygon_px: np.ndarray | None, point: tuple[float, float] | None, margin: float
) -> bool:
    if polygon_px is None or point is None or len(polygon_px) < 3:
        return False
    poly = np.asarray(polygon_px, np.float32).reshape(-1, 1, 2)
    return (
        cv2.pointPolygonTest(poly, (float(point[0]), float(point[1])), True) >= -margin
    )


class Perceiver:
    """Turns frames into observations for one bag profile and camera.

    Args:
        settings: PerceptionSettings (defaults if None).
        profile: The bag's thresholds (Bag 1 if None).
        camera: Intrinsics and pose in the base frame; None: pixel-only points.
            A frame's own intrinsics (from the device) take precedence over
            the camera's; its pose is always the camera's.
    """

    def __init__(
        self,
        settings: PerceptionSettings | None = None,
        profile: BagProfile | None = None,
        camera: CameraModel | None = None,
    ) -> None:
        self.settings = settings or PerceptionSettings()
        self.profile = profile or BAG1
        self.camera = camera

    # ------------------------------------------------------------ public

    def perceive(
        self, frame: RGBDFrame, previous_state: TaskState | None = None
    ) -> Observation:
        """Classify ``frame`` and give its afforded pose points.

        P_s and D_s have the sizes of :meth:`PerceptionSettings.action_sizes`
        in every frame of an active state, except an s2 frame without a
        visible object, whose P_s is empty (no action is possible; the reason
        says "object not visible"). Terminal states have no points.

        Args:
            frame: The RGB-D (or colour-only) frame.
            previous_state: The state before the last action, if known. When
                given and not s3 (only CARRY can take the bag away), a frame
                without bag raises NoBagInViewError instead of reading s4/s5.
        """
        return self.analyze(frame, previous_state).observation

    def analyze(
        self, frame: RGBDFrame, previous_state: TaskState | None = None
    ) -> Analysis:
        """Like :meth:`perceive`, keeping the masks and polygons for drawing."""
        s = self.settings
        seg = segment(frame.color_bgr, s.segmentation)
        labels = seg.label_centroids_px
        a_o = opening_area(labels, s.opening_method)
        polygon = order_by_angle(labels) if len(labels) >= 3 else np.zeros((0, 2))
        cube_c = seg.cube_centroid_px
        width = opening_width_px(labels)
        size = label_size_px(seg.label_areas_px)
        m = Measurements(
            bag_area_px=seg.bag_area_px,
            opening_area_px=a_o,
            n_labels=len(labels),
            cube_area_px=seg.cube_area_px,
            cube_on_bag=_point_in(seg.bag_contour_px, cube_c, 0.0),
            cube_in_opening=a_o > 0 and _point_in(polygon, cube_c, s.opening_margin_px),
            opening_width_px=width,
            label_size_px=size,
        )
        camera = self._camera_for(frame)  # checks the frame size even without depth
        density = self._px_per_m2(frame, camera, seg.bag_centroid_px)
        thresholds = self._thresholds(size, density)
        c = classify(m, self.profile, thresholds)
        if (
            previous_state is not None
            and c.state in (TaskState.SUCCESS, TaskState.FAILURE)
            and TaskState.parse(previous_state) != TaskState.OBJECT_IN_OPENING
        ):
            raise NoBagInViewError(
                f"the frame shows no bag (A_bag=0) after {TaskState.parse(previous_state)}; "
                "only a carry from s3 can take the bag away"
            )
        primary_px, comp_px, comp_z, labels_pc = self._layout(
            c.state, seg, labels, polygon
        )
        deproject = camera if frame.depth_m is not None else None
        primary = self._pose_points(primary_px, labels_pc[0], frame, deproject)
        comp = self._pose_points(comp_px, labels_pc[1], frame, deproject, comp_z)
        obj = self._object(seg, frame, deproject)
        if c.state == TaskState.OPENED:  # P_s2 is the object: PICK aims at its top face
            primary = (obj,) if obj is not None else ()
        extras = {
            "rule": c.rule,
            "eq1": c.eq1,
            "n_labels": len(labels),
            "cube_on_bag": m.cube_on_bag,
            "cube_in_opening": m.cube_in_opening,
            "opening_method": s.opening_method,
            "opening_measure": s.opening_measure,
            "opening_width_px": width,
            "label_size_px": size,
            "min_opening_width_px": thresholds.min_width_px,
            "area_units": s.area_units,
            "px_per_m2": density,
            "area_threshold_px": thresholds.area_threshold_px,
            "opening_threshold_px": thresholds.opening_threshold_px,
            "bag_area_m2": seg.bag_area_px / density,
            "opening_area_m2": a_o / density,
            "cube_area_m2": seg.cube_area_px / density,
            "bag_profile": self.profile.name,
            "positions": "base" if deproject is not None else "pixel-only",
        }
        obs = Observation(
            state=c.state,
            bag_area_px=seg.bag_area_px,
            opening_area_px=a_o,
            cube_area_px=seg.cube_area_px,
            primary_points=primary,
            complementary_points=comp,
            object_point=obj,
            reason=c.reason,
            timestamp_s=frame.timestamp_s,
            extras=extras,
        )
        if c.state == TaskState.OPENED and obj is None:
            log.info("s2 without a visible object: no P_s2 point, no action possible")
        log.debug("perceived %s", obs.summary())
        return Analysis(seg, polygon, c, obs)

    def _px_per_m2(
        self,
        frame: RGBDFrame,
        camera: CameraModel | None,
        at_px: tuple[float, float] | None,
    ) -> float:
        """Table-plane pixels per m^2 of this frame (where the bag is).

        With a camera pose: from the intrinsics and the camera over the table
        plane; without one: the frame's focal lengths at the paper's distance;
        with ``area_units = "paper_px"``: the paper's own density.
        """
        if self.settings.area_units == "paper_px":
            return PAPER_PX_PER_M2
        if camera is None:
            return nominal_px_per_m2(frame.intrinsics)
        try:
            return table_px_per_m2(camera, self.settings.table_z_m, at_px)
        except InvalidValueError:  # the bag's pixel ray misses the table
            return table_px_per_m2(camera, self.settings.table_z_m)

    def _thresholds(self, label_size: float, px_per_m2: float) -> Thresholds:
        """The profile's thresholds in this frame's pixels, and the width rule."""
        s = self.settings
        min_width = 0.0
        if s.opening_measure == "width":
            min_width = s.opening_min_width_labels * label_size
        pixels = self.profile.pixels(px_per_m2)
        return Thresholds(
            pixels.area_threshold_px,
            pixels.opening_threshold_px,
            min_width,
            px_per_m2,
        )

    # ------------------------------------------------------------ layout

    def _bag_corners(self, seg: Segmentation, labels: np.ndarray) -> np.ndarray:
        """(4, 2) corners of the bag's frame, side 0 -> 1 at the opening.

        ``grid_anchor = "opening"``: the side nearest the labels where a bag
        and labels are seen, else the tie rule of ``grids.anchored_corners``
        (with the labels standing in for the bag outline, their mean says
        nothing about a side). ``"min_rect"``: from the image's top-left.
        """
        contour = seg.bag_contour_px
        outline = contour if contour is not None else order_by_angle(labels)
        if self.settings.grid_anchor == "min_rect":
            return ordered_corners(outline)
        opening = labels.mean(axis=0) if contour is not None and len(labels) else None
        return anchored_corners(outline, opening)

    def _layout(
        self,
        state: TaskState,
        seg: Segmentation,
        labels: np.ndarray,
        polygon: np.ndarray,
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray | None, tuple[str, str]]:
        """P_s (n, 2) and D_s (m, 2) pixels, D heights (m,) for lift/carry poses
        (None: D points take the surface depth), and the two point labels.
        """
        s = self.settings
        empty = np.zeros((0, 2))
        if state in (TaskState.SUCCESS, TaskState.FAILURE):
            return empty, empty, None, ("", "")
        contour = seg.bag_contour_px
        if contour is None:  # labels-without-bag: the labels stand in for the bag
            contour = polygon if len(polygon) >= 3 else None
        if state == TaskState.FOLDED:
            if contour is None:
                centre = labels.mean(axis=0)
                grid = np.repeat(centre[None], s.zeta * s.zeta, axis=0)
                anchor = tuple(centre)
            else:
                anchor = seg.bag_centroid_px or tuple(np.mean(contour, axis=0))
                grid = quad_grid(self._bag_corners(seg, labels), s.zeta, s.zeta)
                grid = pull_inside(grid, contour, anchor)
            lifts = np.repeat(np.array([anchor]), len(s.lift_heights_m), axis=0)
            heights = np.array([s.table_z_m + h for h in s.lift_heights_m])
            return grid, lifts, heights, ("grid", "lift")
        anchor = seg.bag_centroid_px
        corners = self._bag_corners(seg, labels)
        if state == TaskState.EXPANDED:
            target = labels.mean(axis=0)
            pts, side = edge_points(corners, target, s.edge_points, s.edge_inset_frac)
            pts = pull_inside(pts, contour, anchor)
            drags = drag_targets(side, s.drag_depth_fracs, s.drag_lateral_fracs)
            return pts, drags, None, ("edge", "drag")
        if state == TaskState.OPENED:
            if s.grid_anchor == "opening":
                mouth = (corners[0] + corners[1]) / 2 - corners.mean(axis=0)
                place_corners = corners_facing(polygon, mouth)
            else:
                place_corners = ordered_corners(polygon)
            places = quad_grid(
                place_corners, s.place_grid, s.place_grid, s.place_grid_scale
            )
            # P_s2 is the object's own point (analyze): no pixel to deproject here
            return empty, places, None, ("object", "place")
        # OBJECT_IN_OPENING
        grid = quad_grid(corners, s.s3_grid, s.s3_grid)
        grid = pull_inside(grid, contour, anchor)
        carry = np.array([anchor])
        return (
            grid,
            carry,
            np.array([s.table_z_m + s.carry_height_m]),
            ("grid", "carry"),
        )

    # ------------------------------------------------------------ geometry

    def _camera_for(self, frame: RGBDFrame) -> CameraModel | None:
        """The camera to deproject with: the frame's intrinsics, the settings' pose."""
        if self.camera is None:
            return None
        k = frame.intrinsics or self.camera.intrinsics
        if (k.height, k.width) != (frame.height, frame.width):
            raise FrameSizeMismatchError(
                "color_bgr",
                f"{frame.width}x{frame.height}",
                f"the camera intrinsics' size {k.width}x{k.height}",
            )
        if k is self.camera.intrinsics:
            return self.camera
        return CameraModel(k, self.camera.T_base_camera)

    def _positions(
        self, uv: np.ndarray, frame: RGBDFrame, camera: CameraModel
    ) -> np.ndarray:
        """Base-frame points (N, 3) of (N, 2) pixels; a hole retries a wider window."""
        s = self.settings
        depth = frame.depth_m
        z, ok = window_depths(uv, depth, s.depth_window_px)
        if not np.all(ok):
            z2, ok2 = window_depths(uv[~ok], depth, s.depth_fallback_window_px)
            if not np.all(ok2):
                bad = uv[~ok][~ok2]
                raise DepthHoleError(
                    [tuple(p) for p in bad.tolist()], s.depth_fallback_window_px
                )
            z[~ok] = z2
        return camera.camera_to_base(deproject_to_camera(uv, z, camera.intrinsics))

    def _object(
        self, seg: Segmentation, frame: RGBDFrame, camera: CameraModel | None
    ) -> PosePoint | None:
        """The object's pose point: its top face's centre with depth, else its blob's centroid."""
        if seg.cube_centroid_px is None:
            return None
        s = self.settings
        if (
            s.object_point == "top_face"
            and camera is not None
            and frame.depth_m is not None
            and seg.cube_contour_px is not None
        ):
            face = top_face_point(
                seg.cube_contour_px,
                frame.depth_m,
                camera,
                s.object_top_band_m,
                mask=seg.cube_mask,
                offset_px=seg.offset_px,
            )
            if face is not None:
                uv, (x, y, z) = face
                return PosePoint(uv, (float(x), float(y), float(z)), "object")
        centroid = np.array([seg.cube_centroid_px])
        return self._pose_points(centroid, "object", frame, camera)[0]

    def _pose_points(
        self,
        uv: np.ndarray,
        label: str,
        frame: RGBDFrame,
        camera: CameraModel | None,
        heights_m: np.ndarray | None = None,
    ) -> tuple[PosePoint, ...]:
        """PosePoints of (N, 2) pixels; pixel-only when ``camera`` is None.

        Without ``heights_m`` each point is the surface under its pixel. With
        them (the lift and carry poses) every point takes the x, y under the
        first pixel and its own height (N,), metres in the base frame.
        """
        uv = np.asarray(uv, float).reshape(-1, 2)
        if len(uv) == 0:
            return ()
        if camera is None:
            return tuple(PosePoint((u, v), None, label) for u, v in uv.tolist())
        if heights_m is None:
            xyz = self._positions(uv, frame, camera)
        else:
            x, y, _z = self._positions(uv[:1], frame, camera)[0]
            heights = np.asarray(heights_m, float).reshape(-1)
            xyz = np.column_stack(
                [np.full(len(heights), x), np.full(len(heights), y), heights]
            )
        return tuple(
            PosePoint(tuple(p), tuple(q), label)
            for p, q in zip(uv.tolist(), xyz.tolist(), strict=True)
        )
