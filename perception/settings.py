"""The perceiver's settings: one frozen dataclass, defaults in one place, loadable from TOML.

Where each default comes from (the authors' public code, the paper's Table 5,
or the project's own choice) is listed in docs/perception.md.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from perception.opening import OPENING_METHODS
from perception.segmentation import SegmentationSettings
from perception.settings_io import from_mapping, read_toml, to_mapping
from plugins import layouts
from plugins.checks import check_table
from plugins.errors import ConfigError, InvalidValueError
from plugins.states import TaskState


def _finite(value: Any) -> bool:
    """True for a real (non-bool) finite number."""
    return (
        isinstance(value, int | float)
        and not isinstance(value, bool)
        and math.isfinite(value)
    )


#: How an opening is judged: "width" (area and width) or "area" (A_oth only).
OPENING_MEASURES = ("width", "area")

#: How the profile's areas become pixels: per frame ("metric") or as printed.
AREA_UNITS = ("metric", "paper_px")

#: How grids are oriented: from the opening (any yaw) or the image's top-left.
GRID_ANCHORS = ("opening", "min_rect")

#: Where the object's pose point is: its top face (from the depth) or its blob's centroid.
OBJECT_POINTS = ("top_face", "centroid")

#: The 9 lift heights of D_s0 above the table (plugins.layouts holds them).
DEFAULT_LIFT_HEIGHTS_M: tuple[float, ...] = layouts.LIFT_HEIGHTS_M


#: The most points along one side of a pose-point grid (zeta, s3_grid, ...): a
#: grid of n gives up to n x n pose points and each a row of every learner's
#: table; the paper's grids have a handful.
MAX_GRID_SIDE = 100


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
        opening_measure: "width" (default): an opening must exceed A_oth *and*
            be wider than ``opening_min_width_labels`` label sizes, so labels
            almost on a line (a flat closed bag) never read as opened;
            "area": A_oth alone (the measure before the width check).
        area_units: "metric" (default): the profile's m^2 areas are converted
            to each frame's pixels with the camera's table-plane density
            (``perception.metric``); "paper_px": the paper's pixel figures are
            used as they are, whatever the camera (the behaviour before).
        grid_anchor: "opening": grids are anchored to the opening (the labels'
            side, else the bag's major axis), so an index means the same place
            on the bag at any yaw; "min_rect": ordered from the minimum-area
            rectangle's top-left corner in the image (holds below 45 degrees).
        opening_min_width_labels: The label polygon's width (across the line or
            parabola its labels follow, ``opening.opening_width_px``) must
            exceed this many label blob sizes (median equivalent diameter) to
            count as an opening.
        object_point: "top_face" (default): the object's pose point is the
            centre of the red blob's top face, found in the depth
            (``perception.object_point``); "centroid": the blob's pixel
            centroid (the point before; off the object's centre toward the
            image centre by its visible sides).
        object_top_band_m: Height below the blob's highest point still taken
            as its top face, metres.
    """

    segmentation: SegmentationSettings = field(default_factory=SegmentationSettings)
    opening_method: str = "polygon"
    # The layout's defaults live once, in the contract (plugins.layouts).
    zeta: int = layouts.GRID_ZETA
    s3_grid: int = layouts.S3_GRID
    edge_points: int = layouts.EDGE_POINTS
    edge_inset_frac: float = layouts.EDGE_INSET_FRAC
    drag_depth_fracs: tuple[float, ...] = layouts.DRAG_DEPTH_FRACS
    drag_lateral_fracs: tuple[float, ...] = layouts.DRAG_LATERAL_FRACS
    place_grid: int = layouts.PLACE_GRID
    place_grid_scale: float = layouts.PLACE_GRID_SCALE
    lift_heights_m: tuple[float, ...] = DEFAULT_LIFT_HEIGHTS_M
    carry_height_m: float = layouts.CARRY_HEIGHT_M
    table_z_m: float = 0.0
    depth_window_px: int = 5
    depth_fallback_window_px: int = 21
    opening_margin_px: float = 3.0
    opening_measure: str = "width"
    opening_min_width_labels: float = 1.25
    area_units: str = "metric"
    grid_anchor: str = "opening"
    object_point: str = "top_face"
    object_top_band_m: float = 0.005

    def __post_init__(self) -> None:
        if self.opening_method not in OPENING_METHODS:
            raise InvalidValueError(
                "opening_method", self.opening_method, "'polygon' or 'paper'"
            )
        if self.opening_measure not in OPENING_MEASURES:
            raise InvalidValueError(
                "opening_measure", self.opening_measure, "'width' or 'area'"
            )
        if self.grid_anchor not in GRID_ANCHORS:
            raise InvalidValueError(
                "grid_anchor", self.grid_anchor, "'opening' or 'min_rect'"
            )
        if self.object_point not in OBJECT_POINTS:
            raise InvalidValueError(
                "object_point", self.object_point, "'top_face' or 'centroid'"
            )
        if self.area_units not in AREA_UNITS:
            raise InvalidValueError(
                "area_units", self.area_units, "'metric' or 'paper_px'"
            )
        for name in ("zeta", "s3_grid", "edge_points", "place_grid"):
            value = getattr(self, name)
            integer = isinstance(value, int) and not isinstance(value, bool)
            if not integer or not 1 <= value <= MAX_GRID_SIDE:
                # a grid is squared into pose points and, with the heights, actions
                raise InvalidValueError(
                    name, value, f"an integer in [1, {MAX_GRID_SIDE}]"
                )
        for name in ("depth_window_px", "depth_fallback_window_px"):
            value = getattr(self, name)
            if value < 1 or value % 2 == 0:
                raise InvalidValueError(name, value, "an odd window size >= 1")
        for name in ("drag_depth_fracs", "drag_lateral_fracs", "lift_heights_m"):
            values = getattr(self, name)
            if not values or not all(_finite(v) for v in values):
                raise InvalidValueError(
                    name, values, "a non-empty list of finite numbers"
                )
        if min(self.lift_heights_m) <= 0:
            raise InvalidValueError(
                "lift_heights_m", self.lift_heights_m, "heights > 0 m"
            )
        # (name, low, high, low included): the scalar geometry settings.
        for name, low, high, closed in (
            ("edge_inset_frac", 0.0, 1.0, True),
            ("place_grid_scale", 0.0, 1.0, False),
            ("carry_height_m", 0.0, math.inf, False),
            ("table_z_m", -math.inf, math.inf, True),
            ("opening_margin_px", 0.0, math.inf, True),
            ("opening_min_width_labels", 0.0, math.inf, False),
            ("object_top_band_m", 0.0, 0.2, False),
        ):
            value = getattr(self, name)
            ok = _finite(value) and (low <= value if closed else low < value)
            if not ok or value > high:
                if math.isinf(low):
                    expected = "a finite number"
                elif math.isinf(high):
                    expected = f"a finite number {'>=' if closed else '>'} {low}"
                else:
                    expected = f"a number in {'[' if closed else '('}{low}, {high}]"
                raise InvalidValueError(name, value, expected)

    @classmethod
    def before_issue_15(cls, **overrides: Any) -> PerceptionSettings:
        """The pipeline before metric areas, the width rule and opening-anchored grids.

        Kept selectable so benchmarks can run both on the same frames.
        """
        old = {
            "opening_measure": "area",
            "area_units": "paper_px",
            "grid_anchor": "min_rect",
        }
        return cls(**{**old, **overrides})

    def action_sizes(self) -> dict[TaskState, tuple[int, int]]:
        """(|P_s|, |D_s|) that every frame of each active state yields with these settings.

        With the defaults this is ``plugins.actions.DEFAULT_ACTION_SIZES``. The
        sizes never change from frame to frame (learners fix their table size
        per state on first sight), with one exception: an s2 frame in which
        the object is not visible has no P_s2 point at all (0, not 1), so it
        affords no action and the caller must skip it.
        """
        return {
            TaskState.FOLDED: (self.zeta * self.zeta, len(self.lift_heights_m)),
            TaskState.EXPANDED: (
                self.edge_points,
                len(self.drag_depth_fracs) * len(self.drag_lateral_fracs),
            ),
            TaskState.OPENED: (1, self.place_grid * self.place_grid),
            TaskState.OBJECT_IN_OPENING: (self.s3_grid * self.s3_grid, 1),
        }

    def to_dict(self) -> dict[str, Any]:
        """A table :meth:`from_dict` reads back: tuples as lists, ``segmentation`` nested.

        A None (``segmentation.roi_px``: the whole frame) is left out: TOML has
        no null, and leaving it out gives the same default back.
        """
        return to_mapping(self)

    @classmethod
    def from_dict(
        cls, data: dict[str, Any], source: str = "<dict>"
    ) -> PerceptionSettings:
        """Build from a table; ``segmentation`` may be a nested table."""
        data = dict(check_table(source, "perception", data))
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
