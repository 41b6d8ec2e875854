"""One step of the loop, composed from the wings: observe, plan, execute.

:class:`Loop` owns a world, a perceiver (or the sim's oracle) and a planner.
``observe()`` returns an Observation; ``act(action, observation)`` plans the
primitive pair, runs it (or, with ``planning = "skip"`` in the sim, builds the
executed TCP events straight from the primitives' own targets, the same events
a perfect execution reports) and returns what happened with its timings.
"""

from __future__ import annotations

import logging
import math
import time
from dataclasses import dataclass, field, replace
from typing import TYPE_CHECKING, Any

import numpy as np

from bagbot.config import RunConfig
from bagbot.world import ModelWorld, World
from motion.errors import MotionError
from perception.settings import PerceptionSettings
from plugins.actions import Action
from plugins.errors import BagbotError
from plugins.observation import Observation

if TYPE_CHECKING:  # built on first use: the planner imports TOPP-RA
    from motion.planner import Planner
    from perception.pipeline import Perceiver

log = logging.getLogger(__name__)

#: Step statuses: what the runner does with the step.
EXECUTED = "executed"  # a valid training step
INFEASIBLE = "infeasible"  # the planner refused: nothing moved
FAILED = "failed"  # execution failed (connection lost, tracking): never a training step
#: Points of the bag outline kept for the step log's perceived scene.
SCENE_OUTLINE_POINTS = 48


@dataclass
class ActResult:
    """What happened when an action was planned and executed."""

    status: str
    plan_summary: dict[str, Any] | None = None
    motion_s: float = 0.0
    gripper_events: int = 0
    outcome: dict[str, Any] | None = None
    message: str = "ok"
    timings_ms: dict[str, float] = field(default_factory=dict)
    #: The executed plan sampled for ``bagbot view`` (PlanTrack.to_dict), or None.
    track: dict[str, Any] | None = None
    #: A failed act the operator declined (nothing moved; not the cell's failure).
    declined: bool = False


def _events_from_moves(
    planner: Planner | _PrimitiveGeometry, action: Action
) -> list[tuple[str, str, tuple[float, float, float]]]:
    """Executed TCP events of a perfect execution: each move's target, in order."""
    from motion.primitives import complementary_moves, primary_moves

    primary = action.primary_point.position_m if action.primary_point else None
    second = (
        action.complementary_point.position_m if action.complementary_point else None
    )
    if primary is None or second is None:
        raise BagbotError("the action's pose points have no base-frame position")
    first = primary_moves(action.primary, planner.frame, planner.settings, primary)
    then = complementary_moves(
        action.complementary, planner.frame, planner.settings, first.end_m, second
    )
    events = []
    for seq in (first, then):
        for move in seq.moves:
            events.append(
                (seq.primitive.value, move.name, tuple(float(v) for v in move.target_m))
            )
    return events


def _path_length_m(
    events: list[tuple[str, str, tuple[float, float, float]]], start: tuple[float, ...]
) -> float:
    total, last = 0.0, start
    for _, _, xyz in events:
        total += math.dist(last, xyz)
        last = xyz
    return total + math.dist(last, start)


class _PrimitiveGeometry:
    """What the skip-planning loop needs of the planner: the table frame and primitive settings.

    The frame is :func:`motion.table_frame.table_frame` on the default cell's
    model, as the planner measures it, without importing the planner (and
    TOPP-RA, a second per process).
    """

    def __init__(self) -> None:
        from motion.cell import load_cell
        from motion.model import RobotModel
        from motion.primitive_settings import PrimitiveSettings
        from motion.table_frame import table_frame

        cell = load_cell()
        self.model = RobotModel.load(cell)
        self.frame = table_frame(self.model, cell)
        self.settings = PrimitiveSettings()
        self.start_q = self.model.home_q


class Loop:
    """World + perception + planning for one run (see module docstring)."""

    def __init__(self, config: RunConfig, world: World, seed: int = 0) -> None:
        self.config = config
        self.world = world
        # [sim] observer and planning apply to a world whose bag is a model
        self.sim = isinstance(world, ModelWorld)
        self.observer = config.sim.observer if self.sim else "perception"
        if self.observer == "oracle" and config.perception != PerceptionSettings():
            log.warning(
                '[sim] observer = "oracle" reads the sim world\'s ground truth and '
                "no frame: the run's [perception] table is not used"
            )
        self.planning = config.sim.planning if self.sim else "full"
        if not self.sim and (config.sim.observer, config.sim.planning) != (
            "perception",
            "full",
        ):
            log.warning(
                "[sim] observer = %r and planning = %r apply to the sim world only: "
                "world %r perceives its frames and plans every action",
                config.sim.observer,
                config.sim.planning,
                getattr(world, "name", type(world).__name__),
            )
        self._perceiver: Perceiver | None = None
        self._planner: Planner | _PrimitiveGeometry | None = None
        #: The perceived scene of the last observe() (see bagbot.view.track), or None.
        self.last_scene: dict[str, Any] | None = None

    # ------------------------------------------------------------ parts

    @property
    def perceiver(self) -> Perceiver:
        """The perception pipeline for the world's bag profile and camera."""
        if self._perceiver is None:
            from perception.pipeline import Perceiver

            # the run's [perception] on the world's table plane: lift and carry
            # heights, and the areas' camera-to-table distance, are measured from it
            self._perceiver = Perceiver(
                replace(self.config.perception, table_z_m=self.table_z_m()),
                self.world.profile,
                self.world.camera,
            )
        return self._perceiver

    def table_z_m(self) -> float:
        """Height of the world's table plane, base frame, metres.

        The real world's cell config holds it (``bagbot calibrate --table``
        measures it); the sim world has its own; otherwise the default 0.
        """
        cell = getattr(self.world, "cell", None)
        if cell is not None:
            return float(cell.table_z_m)
        return float(getattr(self.world, "table_z_m", 0.0))

    @property
    def planner(self) -> Planner | _PrimitiveGeometry:
        """The motion planner on the world's cell (only its primitive geometry when skipping).

        The real world carries the cell of its cell config (workspace box,
        table, speed scaling); planning on that same cell keeps the plan and
        the driver's re-check in agreement. Worlds without one get the default cell.
        """
        if self._planner is None:
            if self.planning == "skip":
                self._planner = _PrimitiveGeometry()
            else:
                from motion.planner import Planner

                self._planner = Planner(
                    cell=getattr(self.world, "cell", None),
                    backend=self.config.sim.planner_backend,
                )
            if isinstance(self.world, ModelWorld):
                self.world.set_fingertip_drop(self._planner.frame.fingertip_drop_m)
        return self._planner

    def prepare(self) -> None:
        """Build the parts now (so the first step's timing is a step's)."""
        if self.observer == "perception":
            _ = self.perceiver
        _ = self.planner

    # ------------------------------------------------------------ steps

    def observe(self, timings: dict[str, float] | None = None) -> Observation:
        """Capture and perceive one frame (or read the sim's ground truth)."""
        t0 = time.perf_counter()
        if self.observer == "oracle" and isinstance(self.world, ModelWorld):
            obs = self.world.truth_observation()
            from bagbot.view.track import scene_summary

            self.last_scene = scene_summary(obs, None, None, None)
            if timings is not None:
                timings["observe_ms"] = (
                    timings.get("observe_ms", 0.0) + (time.perf_counter() - t0) * 1e3
                )
            return obs
        frame = self.world.observe()
        t1 = time.perf_counter()
        analysis = self.perceiver.analyze(frame)
        obs = analysis.observation
        self.last_scene = self._scene(analysis)
        if timings is not None:
            timings["render_ms"] = timings.get("render_ms", 0.0) + (t1 - t0) * 1e3
            timings["perceive_ms"] = (
                timings.get("perceive_ms", 0.0) + (time.perf_counter() - t1) * 1e3
            )
        return obs

    def _scene(self, analysis: Any) -> dict[str, Any]:
        """The perceived scene for the step log's ``view`` (outlines on the table plane)."""
        from bagbot.view.track import scene_summary
        from perception.geometry import table_points_from_pixels

        seg = analysis.segmentation
        outline = seg.bag_contour_px
        if outline is not None and len(outline) > SCENE_OUTLINE_POINTS:
            keep = np.linspace(0, len(outline), SCENE_OUTLINE_POINTS, endpoint=False)
            outline = np.asarray(outline)[keep.astype(int)]
        z = self.table_z_m()
        return scene_summary(
            analysis.observation,
            outline,
            analysis.opening_polygon_px,
            lambda uv: table_points_from_pixels(uv, self.world.camera, z),
        )

    def act(self, action: Action) -> ActResult:
        """Plan and execute ``action``; the world changes accordingly."""
        timings: dict[str, float] = {}
        planner = self.planner
        t0 = time.perf_counter()
        if self.planning == "skip":
            try:
                events = _events_from_moves(planner, action)
            except BagbotError as exc:
                return ActResult(
                    INFEASIBLE, message=str(exc), timings_ms={"plan_ms": 0.0}
                )
            t1 = time.perf_counter()
            assert isinstance(self.world, ModelWorld)  # planning = "skip" only there
            outcome = self.world.apply_events(events)
            start = tuple(float(v) for v in planner.model.tcp_position(planner.start_q))
            length = _path_length_m(events, start)
            motion_s = length / self.config.timing.nominal_tcp_speed_m_s
            grippers = sum(
                1 for e in events if e[1] in ("descend", "lift", "drag", "lower")
            )
            timings["plan_ms"] = (t1 - t0) * 1e3
            timings["execute_ms"] = (time.perf_counter() - t1) * 1e3
            summary = {
                "planning": "skipped",
                "segments": [e[1] for e in events],
                "duration_s_estimated": round(motion_s, 4),
            }
            return ActResult(
                EXECUTED,
                summary,
                motion_s,
                grippers,
                outcome.to_dict(),
                timings_ms=timings,
            )
        try:
            plan = planner.plan(action)
        except (MotionError, BagbotError) as exc:
            log.info("plan refused: %s", exc)
            return ActResult(
                INFEASIBLE,
                message=f"{type(exc).__name__}: {exc}",
                timings_ms={"plan_ms": (time.perf_counter() - t0) * 1e3},
            )
        t1 = time.perf_counter()
        timings["plan_ms"] = (t1 - t0) * 1e3
        before = getattr(self.world, "last_outcome", None)
        try:
            result = self.world.execute(plan)
        except (MotionError, BagbotError, OSError, ConnectionError) as exc:
            timings["execute_ms"] = (time.perf_counter() - t1) * 1e3
            # what a world recorded of this execution before it failed (the
            # physics' table contacts), never the last step's
            partial = getattr(self.world, "last_outcome", None)
            return ActResult(
                FAILED,
                plan.summary(),
                plan.duration_s,
                len(plan.gripper_events),
                partial.to_dict()
                if partial is not None and partial is not before
                else None,
                message=f"{type(exc).__name__}: {exc}",
                timings_ms=timings,
                declined=bool(getattr(exc, "operator_declined", False)),
            )
        timings["execute_ms"] = (time.perf_counter() - t1) * 1e3
        outcome = getattr(self.world, "last_outcome", None)
        status = EXECUTED if result.success else FAILED
        from bagbot.view.track import view_record

        return ActResult(
            status,
            plan.summary(),
            plan.duration_s,
            len(plan.gripper_events),
            outcome.to_dict() if outcome is not None else None,
            message=result.message,
            timings_ms=timings,
            track=view_record(None, plan)["track"],
        )

    def close(self) -> None:
        """Release the world."""
        self.world.close()
