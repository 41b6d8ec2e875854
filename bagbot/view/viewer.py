"""The two pages: one dry-run plan (:func:`plan_view`) and a run's training steps (:func:`run_view`).

Both draw the cell (table, TCP workspace box), the arm on the planner's
robot model and a plan's TCP path with its segment boundaries, contact
segments and gripper events, under a time slider that plays at true speed.
The run page adds, per step read from the run directory's ``steps.jsonl``,
the perceived scene (bag outline, opening, object, the P_s and D_s points),
the action chosen and the outcome, with a step selector.
"""

from __future__ import annotations

import logging
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from bagbot.view.scene import ArmDrawer, Timeline, draw_cell, draw_track
from bagbot.view.track import PlanTrack
from plugins.errors import InvalidValueError, StateFileError

log = logging.getLogger(__name__)

#: Where a new page's camera stands and looks, base frame, metres.
CAMERA_AT_M = (1.3, -0.95, 0.72)
LOOK_AT_M = (0.5, 0.0, 0.2)
#: Colours of the perceived scene, RGB 0..255.
BAG_RGB = (235, 235, 235)
OPENING_RGB = (40, 200, 60)
OBJECT_RGB = (220, 30, 30)
PRIMARY_RGB = (255, 140, 0)
COMPLEMENTARY_RGB = (150, 60, 220)
CHOSEN_RGB = (255, 230, 0)


def _camera(server: Any) -> None:
    server.initial_camera.position = CAMERA_AT_M
    server.initial_camera.look_at = LOOK_AT_M


def plan_view(
    server: Any, planner: Any, plan: Any, title: str = ""
) -> Callable[[], None]:
    """Draw one plan (``bagbot dry-run --view``); returns the clean-up of the play-back."""
    _camera(server)
    draw_cell(server, planner.cell)
    track = PlanTrack.from_plan(plan)
    draw_track(server, planner.model, track)
    server.gui.add_markdown(
        f"**{title or 'dry-run'}**\n\nblue: TCP path, red: contact segments, "
        "dots: segment boundaries, cubes: gripper events"
    )
    arm = ArmDrawer(server, planner.model)
    timeline = Timeline(server, arm, track)
    return timeline.close


def _loop(points: list[list[float]]) -> np.ndarray:
    """(K+1, 2, 3)-ready closed polyline of (K, 3) points, lifted 2 mm above its surface."""
    p = np.asarray(points, float) + np.array([0.0, 0.0, 0.002])
    return np.stack([p, np.roll(p, -1, axis=0)], axis=1)


def draw_scene(
    server: Any, scene: dict[str, Any], chosen: dict[str, Any] | None
) -> None:
    """The perceived scene of one step under ``/step/scene`` (see track.scene_summary)."""
    name = "/step/scene"
    for key, rgb in (("bag_outline_m", BAG_RGB), ("opening_m", OPENING_RGB)):
        pts = scene.get(key)
        if pts and len(pts) >= 3:
            seg = _loop(pts)
            server.scene.add_line_segments(
                f"{name}/{key}",
                seg,
                np.full((*seg.shape[:2], 3), rgb, np.uint8),
                thickness=3.0,
                thickness_units="screen",
            )
    for key, rgb, size in (
        ("primary_m", PRIMARY_RGB, 0.012),
        ("complementary_m", COMPLEMENTARY_RGB, 0.009),
    ):
        pts = np.asarray(scene.get(key) or [], float).reshape(-1, 3)
        if len(pts):
            server.scene.add_point_cloud(
                f"{name}/{key}",
                points=pts,
                colors=np.full((len(pts), 3), rgb, np.uint8),
                point_size=size,
                point_shape="circle",
            )
    if scene.get("object_m") is not None:
        server.scene.add_box(
            f"{name}/object",
            color=OBJECT_RGB,
            dimensions=(0.04, 0.04, 0.04),
            position=tuple(
                np.asarray(scene["object_m"], float) + np.array([0, 0, 0.02])
            ),
        )
    for which in ("primary_point", "complementary_point"):
        point = (chosen or {}).get(which) or {}
        if point.get("base_m") is not None:
            server.scene.add_icosphere(
                f"{name}/chosen_{which}",
                radius=0.018,
                color=CHOSEN_RGB,
                position=tuple(point["base_m"]),
            )


def read_steps(run_dir: str | Path) -> list[dict[str, Any]]:
    """The training records of a run directory's step log (StateFileError if it has none)."""
    from bagbot.runlog import LOG_NAME, read_log

    path = Path(run_dir)
    if not path.is_dir():
        why = "it is a file" if path.exists() else "it does not exist"
        raise StateFileError(str(path), f"not a run directory ({why})")
    log_path = path / LOG_NAME
    if log_path.is_dir():
        raise StateFileError(str(log_path), "is a folder, expected the run's step log")
    if not log_path.is_file():
        raise StateFileError(str(log_path), _why_no_log(path))
    records = [r for r in read_log(log_path).records if r.get("kind") == "train"]
    if not records:
        raise StateFileError(str(log_path), "holds no training step yet")
    return records


def _why_no_log(run_dir: Path) -> str:
    """Why a folder has no step log: an interrupted start, or no run of ``bagbot train`` at all."""
    from bagbot.checkpoint import load_checkpoint
    from bagbot.run_dir import CONFIG_NAME
    from bagbot.run_lock import LOCK_NAME
    from plugins.errors import BagbotError

    try:
        taken = int(load_checkpoint(run_dir).get("log_records", 0))
    except (BagbotError, TypeError, ValueError):
        taken = 0
    if taken > 0:  # steps were logged: the log went away
        return (
            f"missing, though the run's checkpoint holds {taken} records: the log "
            "was deleted or moved; put it back to view or resume the run"
        )
    if (run_dir / CONFIG_NAME).is_file():
        return (
            "missing: the run was stopped before its first step; continue it with "
            f"bagbot train --resume {run_dir}"
        )
    if (run_dir / LOCK_NAME).is_file():
        return (
            "missing: the run was stopped before its config was written; start it "
            f"again with bagbot train --run-dir {run_dir}"
        )
    return "missing: not a run directory of bagbot train"


def step_text(record: dict[str, Any]) -> str:
    """The markdown panel of one step: state, action, outcome, reward."""
    obs = record.get("observation", {})
    nxt = record.get("next_observation", {})
    action = record.get("action") or {}
    lines = [
        f"**record {record.get('record')}**"
        + (
            f", training step {record['step']}"
            if "step" in record
            else " (not counted)"
        ),
        f"state **{obs.get('state', '?')}**: {obs.get('reason', '')}",
        f"P_s {obs.get('n_primary', 0)} points, D_s {obs.get('n_complementary', 0)} points",
    ]
    if action:
        lines.append(
            f"action **{action.get('primary', '?')}+{action.get('complementary', '?')}** "
            f"index {action.get('index', '?')} (i {action.get('i', '?')}, j {action.get('j', '?')})"
        )
    lines.append(f"status **{record.get('status', '?')}**: {record.get('message', '')}")
    if record.get("outcome"):
        lines.append(f"outcome {record['outcome'].get('result', record['outcome'])}")
    if "reward" in record:
        lines.append(
            f"reward {record['reward']:.3f}, next state **{nxt.get('state', '?')}**, "
            f"success {record.get('success')}"
        )
    if not (record.get("view") or {}).get("track"):
        lines.append("_no plan track in the log for this step_")
    return "\n\n".join(lines)


class RunView:
    """The run page: a step selector redrawing the scene, plan and arm of the chosen step."""

    def __init__(
        self, server: Any, model: Any, cell: Any, records: list[dict[str, Any]]
    ) -> None:
        self.server = server
        self.model = model
        self.records = records
        self.timeline: Timeline | None = None
        self.root: Any = None
        _camera(server)
        draw_cell(server, cell)
        self.arm = ArmDrawer(server, model)
        self.arm.update(model.home_q)
        self.picker = server.gui.add_slider(
            "step (log record)",
            min=0,
            max=max(len(records) - 1, 1),
            step=1,
            initial_value=0,
        )
        self.text = server.gui.add_markdown("")
        server.gui.add_markdown(
            "white: bag outline, green: opening, red cube: object, orange: P_s, "
            "purple: D_s, yellow: the chosen points; blue/red line: TCP path (red: contact)"
        )
        self.picker.on_update(lambda _: self.show(int(self.picker.value)))

    def show(self, index: int) -> None:
        """Draw record ``index`` (0-based position among the training records)."""
        # a one-step run's slider still spans 0..1 (viser needs min < max)
        record = self.records[min(max(index, 0), len(self.records) - 1)]
        if self.root is not None:
            self.root.remove()  # the last step's scene and plan, children included
        self.root = self.server.scene.add_frame("/step", show_axes=False)
        view = record.get("view") or {}
        if view.get("scene"):
            draw_scene(self.server, view["scene"], record.get("action"))
        if self.timeline is not None:
            self.timeline.close()
            for h in (
                self.timeline.slider,
                self.timeline.play,
                self.timeline.spheres,
                self.timeline.status,
            ):
                h.remove()
            self.timeline = None
        if view.get("track"):
            track = PlanTrack.from_dict(view["track"])
            draw_track(self.server, self.model, track, name="/step/plan")
            self.timeline = Timeline(self.server, self.arm, track)
        else:
            self.arm.update(self.model.home_q)
        self.text.content = step_text(record)

    def close(self) -> None:
        """Stop the play-back thread."""
        if self.timeline is not None:
            self.timeline.close()


def first_index(records: list[dict[str, Any]], step: int | None) -> int:
    """The position among ``records`` of log record ``step`` (None: 0); InvalidValueError if absent."""
    if step is None:
        return 0
    numbers = [r.get("record") for r in records]
    if step not in numbers:
        raise InvalidValueError(
            "--step",
            step,
            f"a record number of this run's training steps, {numbers[0]}..{numbers[-1]}",
        )
    return numbers.index(step)


def run_view(
    server: Any, run_dir: str | Path, step: int | None, model: Any, cell: Any
) -> Callable[[], None]:
    """Draw a run's training steps (``bagbot view``), showing ``step`` (a record number) first."""
    records = read_steps(run_dir)
    first = first_index(records, step)
    page = RunView(server, model, cell, records)
    page.picker.value = first
    page.show(first)
    return page.close
