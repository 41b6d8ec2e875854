"""The perceiver: one RGB-D frame -> task state, areas and afforded pose points.

Steps: segment (segmentation.py) -> opening area from the label centroids
(opening.py, Algorithm 2 or polygon) -> state (classifier.py, Eq. 1 plus the
added rules) -> the state's P_s and D_s in pixels (grids.py) -> base-frame
positions by deprojecting with the depth image (geometry.py). The result is a
:class:`plugins.Observation`.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import cv2
import numpy as np

from perception.classifier import Classification, Measurements, classify
from perception.errors import DepthHoleError, FrameSizeMismatchError, NoBagInViewError
from perception.frames import RGBDFrame
from perception.geometry import CameraModel, deproject_to_camera, window_depths
from perception.grids import (
    drag_targets,
    edge_points,
    ordered_corners,
    pull_inside,
    quad_grid,
)
from perception.opening import OPENING_METHODS, opening_area, order_by_angle
from perception.profiles import BAG1, BagProfile
from perception.segmentation import Segmentation, SegmentationSettings, segment
from perception.settings_io import from_mapping, read_toml
from plugins.errors import ConfigError, InvalidValueError
from plugins.observation import Observation, PosePoint
from plugins.states import TaskState

log = logging.getLogger(__name__)

#: The 9 lift heights of D_s0 above the table: 0.10 m + 0.033 m * k (the
#: authors' code spaces its heights 0.033 m apart).
DEFAULT_LIFT_HEIGHTS_M: tuple[float, ...] = tuple(
    round(0.10 + 0.033 * k, 3) for k in range(9)
)


@dataclass(frozen=True)
class PerceptionSettings:
    """Every setting of the perceiver; defaults in one place, loadable from TOML.

    Attributes:
        segmentation: HSV thresholds, morphology, ROI (SegmentationSettings).
        opening_method: "polygon" (default) or "paper" (Algorithm 2).
        zeta: Grid parameter of s0: a zeta x zeta grid over the bag (g = zeta^2).
        s3_grid: Side of the s3 grid (9 x 9 = 81 points).
        edge_points: Number of P_s1 points along the bag edge nearest the opening.
        edge_inset_frac: How far P_s1 sits inside that edge, as a fraction of
            the bag's depth across it.
        drag_depth_fracs, drag_lateral_fracs: D_s1 targets (see grids.drag_targets):
            rows across the bag from the opening edge, columns along it.
        place_grid: Side of the D_s2 grid of placing points in the opening.
        place_grid_scale: Shrink of that grid toward the opening's centre.
        lift_heights_m: D_s0 lift heights above the table.
        carry_height_m: Height of the s3 carry pose above the table (above the
            bag's centre).
        table_z_m: Height of the table plane in the base frame.
        depth_window_px: Side of the window whose median valid depth is used.
        depth_fallback_window_px: Wider window tried where the first has no
            valid depth (a hole) before giving up.
        opening_margin_px: The object counts as in the opening when its centre
            is at most this far outside the opening polygon.
    """

    segmentation: SegmentationSettings = field(default_factory=SegmentationSettings)
    opening_method: str = "polygon"
    zeta: int = 3
    s3_grid: int = 9
    edge_points: int = 9
    edge_inset_frac: float = 0.05
    drag_depth_fracs: tuple[float, ...] = (0.5, 0.75, 1.0)
    drag_lateral_fracs: tuple[float, ...] = (-0.25, 0.0, 0.25)
    place_grid: int = 3
    place_grid_scale: float = 0.5
    lift_heights_m: tuple[float, ...] = DEFAULT_LIFT_HEIGHTS_M
    carry_height_m: float = 0.40
    table_z_m: float = 0.0
    depth_window_px: int = 5
    depth_fallback_window_px: int = 21
    opening_margin_px: float = 3.0

    def __post_init__(self) -> None:
        if self.opening_method not in OPENING_METHODS:
            raise InvalidValueError(
                "opening_method", self.opening_method, "'polygon' or 'paper'"
            )
        for name in ("zeta", "s3_grid", "edge_points", "place_grid"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or value < 1:
                raise InvalidValueError(name, value, "an integer >= 1")
        for name in ("depth_window_px", "depth_fallback_window_px"):
            value = getattr(self, name)
            if value < 1 or value % 2 == 0:
                raise InvalidValueError(name, value, "an odd window size >= 1")
        if not self.lift_heights_m or min(self.lift_heights_m) <= 0:
            raise InvalidValueError(
                "lift_heights_m", self.lift_heights_m, "heights > 0 m"
            )
        if not self.drag_depth_fracs or not self.drag_lateral_fracs:
            raise InvalidValueError(
                "drag fractions", self.drag_depth_fracs, "non-empty"
            )

    @classmethod
    def from_dict(
        cls, data: dict[str, Any], source: str = "<dict>"
    ) -> PerceptionSettings:
        """Build from a table; ``segmentation`` may be a nested table."""
        data = dict(data)
        seg = data.pop("segmentation", {})
        try:
            seg_settings = from_mapping(
                SegmentationSettings, seg, f"{source} [segmentation]"
            )
            out = from_mapping(cls, data, source)
        except InvalidValueError as exc:
            raise ConfigError(source, str(exc), exc.name) from exc
        return PerceptionSettings(
            **{k: getattr(out, k) for k in data}, segmentation=seg_settings
        )

    @classmethod
    def from_toml(
        cls, path: str | Path, table: str = "perception"
    ) -> PerceptionSettings:
        """Read ``[perception]`` (or the top level) of a TOML file."""
        data = read_toml(path)
        return cls.from_dict(data.get(table, data), source=f"{path} [{table}]")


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
        m = Measurements(
            bag_area_px=seg.bag_area_px,
            opening_area_px=a_o,
            n_labels=len(labels),
            cube_area_px=seg.cube_area_px,
            cube_on_bag=_point_in(seg.bag_contour_px, cube_c, 0.0),
            cube_in_opening=a_o > 0 and _point_in(polygon, cube_c, s.opening_margin_px),
        )
        c = classify(m, self.profile)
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
        camera = self._camera_for(frame)
        use_depth = frame.depth_m is not None and camera is not None
        primary = self._pose_points(primary_px, labels_pc[0], frame, camera, use_depth)
        if comp_z is None:
            comp = self._pose_points(comp_px, labels_pc[1], frame, camera, use_depth)
        else:
            comp = self._fixed_height_points(
                comp_px, comp_z, labels_pc[1], frame, camera, use_depth
            )
        obj = None
        if cube_c is not None:
            obj = self._pose_points(
                np.array([cube_c]), "object", frame, camera, use_depth
            )[0]
        if c.state == TaskState.OPENED and obj is not None:
            primary = (obj,)
        extras = {
            "rule": c.rule,
            "eq1": c.eq1,
            "n_labels": len(labels),
            "cube_on_bag": m.cube_on_bag,
            "cube_in_opening": m.cube_in_opening,
            "opening_method": s.opening_method,
            "bag_profile": self.profile.name,
            "positions": "base" if use_depth else "pixel-only",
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
        log.debug("perceived %s", obs.summary())
        return Analysis(seg, polygon, c, obs)

    # ------------------------------------------------------------ layout

    def _layout(
        self,
        state: TaskState,
        seg: Segmentation,
        labels: np.ndarray,
        polygon: np.ndarray,
    ):
        """Pixel positions of P_s and D_s; D heights for lift/carry poses."""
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
                grid = quad_grid(ordered_corners(contour), s.zeta, s.zeta)
                grid = pull_inside(grid, contour, anchor)
            lifts = np.repeat(np.array([anchor]), len(s.lift_heights_m), axis=0)
            heights = np.array([s.table_z_m + h for h in s.lift_heights_m])
            return grid, lifts, heights, ("grid", "lift")
        anchor = seg.bag_centroid_px
        corners = ordered_corners(contour)
        if state == TaskState.EXPANDED:
            target = labels.mean(axis=0)
            pts, side = edge_points(corners, target, s.edge_points, s.edge_inset_frac)
            pts = pull_inside(pts, contour, anchor)
            drags = drag_targets(side, s.drag_depth_fracs, s.drag_lateral_fracs)
            return pts, drags, None, ("edge", "drag")
        if state == TaskState.OPENED:
            places = quad_grid(
                ordered_corners(polygon), s.place_grid, s.place_grid, s.place_grid_scale
            )
            obj = np.array([seg.cube_centroid_px]) if seg.cube_centroid_px else empty
            return obj, places, None, ("object", "place")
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

    def _pose_points(
        self, uv, label, frame, camera, use_depth
    ) -> tuple[PosePoint, ...]:
        uv = np.asarray(uv, float).reshape(-1, 2)
        if len(uv) == 0:
            return ()
        if not use_depth:
            return tuple(PosePoint((u, v), None, label) for u, v in uv)
        xyz = self._positions(uv, frame, camera)
        return tuple(
            PosePoint(tuple(p), tuple(q), label) for p, q in zip(uv, xyz, strict=True)
        )

    def _fixed_height_points(
        self,
        uv: np.ndarray,
        heights: np.ndarray,
        label: str,
        frame: RGBDFrame,
        camera: CameraModel | None,
        use_depth: bool,
    ) -> tuple[PosePoint, ...]:
        uv = np.asarray(uv, float).reshape(-1, 2)
        if not use_depth:
            return tuple(PosePoint((u, v), None, label) for u, v in uv.tolist())
        x, y, _z = self._positions(uv[:1], frame, camera)[0].tolist()
        return tuple(
            PosePoint(tuple(p), (x, y, h), label)
            for p, h in zip(
                uv.tolist(), np.asarray(heights, float).tolist(), strict=True
            )
        )
