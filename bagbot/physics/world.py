"""The physics world (``--world mujoco``): a :class:`bagbot.world.World` on MuJoCo.

The same loop as the other worlds: ``observe`` renders the overhead camera's
colour and depth (the arm left out: its waiting pose lies over the bag), the
perception pipeline classifies them, the planner's certified plan is executed
by :class:`bagbot.physics.driver.PhysicsDriver` behind the safety gate, and
the cloth, the cube and the fingers do whatever the physics makes of it. No
response surface decides an outcome.

Set-ups per start step (the authors' human re-arranges the bag likewise), the
bag at a random position (+-``position_range_m``) and yaw (+-``yaw_range_rad``):

1. folded across its length, the mouth side over the rest, the fold line
   ``fold_range_m`` on the mouth's side of the middle (the seam corners single;
   with ``reuse_setups``, the nearest of ``fold_levels`` lines over that range);
2. flat, mouth closed;
3. flat, then the set-up hand lifts the top panel's rim and lays it back
   inward (:meth:`PhysicsWorld.open_mouth`): the mouth gapes;
4. as 3, the cube set down on the cloth at the labels' centroid (where it
   comes to rest is the physics'; it may tip out of the mouth).
"""

from __future__ import annotations

import json
import logging
import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from bagbot.physics.bag import folded_offsets
from bagbot.physics.bag_size import sized_for_bag
from bagbot.physics.camera import PhysicsCamera
from bagbot.physics.driver import PhysicsDriver
from bagbot.physics.scene import over_table
from bagbot.physics.settings import PhysicsSettings, check_driver_period
from bagbot.physics.setups import (
    MadeSetUp,
    cube_aside_m,
    fold_levels_m,
    make_folded_set_up,
    make_opened_set_ups,
    place,
    place_cube,
    settle_asleep,
    yaw_matrix,
)
from bagbot.physics.sim import CellSim
from bagbot.physics.truth import Truth, true_state
from motion.cell import Cell
from motion.drivers.base import ExecutionResult
from motion.model import RobotModel
from motion.plan import Plan
from perception.frames import RGBDFrame
from perception.geometry import CameraModel, default_camera
from perception.profiles import BagProfile, load_profile
from plugins.errors import BagbotError, ConfigError, InvalidValueError, StateFileError

log = logging.getLogger(__name__)


def _rounded(value: float, digits: int) -> float | None:
    """``value`` rounded, or None when it is NaN or infinite."""
    return round(float(value), digits) if np.isfinite(value) else None


@dataclass
class PhysicsOutcome:
    """What one executed plan did, as the physics reports it."""

    primitive: str
    message: str = "ok"
    max_tracking_error_rad: float = 0.0
    table_contacts: list[dict[str, Any]] = field(default_factory=list)
    welded_vertices: list[int] = field(default_factory=list)
    cube_m: tuple[float, float, float] = (0.0, 0.0, 0.0)
    bag_top_z_m: float = 0.0
    #: The lowest centre of a cloth vertex over the table's top face after the
    #: plan and its settling, m (NaN, null in JSON, with none over it): a cloth
    #: radius below the top, cloth was left inside the table (a physics fault,
    #: logged as a warning). Cloth hanging past the table's edge is not counted.
    bag_bottom_z_m: float = 0.0

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready fields."""
        return {
            "primitive": self.primitive,
            "message": self.message,
            "max_tracking_error_rad": round(self.max_tracking_error_rad, 6),
            "table_contacts": self.table_contacts,
            "welded_vertices": self.welded_vertices,
            # None where a diverged physics left no number (JSON has no NaN)
            "cube_m": [_rounded(v, 4) for v in self.cube_m],
            "bag_top_z_m": _rounded(self.bag_top_z_m, 4),
            "bag_bottom_z_m": _rounded(self.bag_bottom_z_m, 4),
        }


class PhysicsWorld:
    """The MuJoCo cell (see module docstring)."""

    name = "mujoco"

    def __init__(
        self,
        settings: PhysicsSettings | None = None,
        seed: int = 0,
        camera: CameraModel | None = None,
        profile: BagProfile | None = None,
        cell: Cell | None = None,
        bag: str = "bag1",
        table_center_m: tuple[float, float] = (0.55, 0.0),
        position_range_m: float = 0.04,
        yaw_range_rad: float = 0.35,
        fold_range_m: tuple[float, float] = (0.02, 0.06),
    ) -> None:
        self.camera = camera or default_camera()
        self.profile = profile or load_profile(bag)
        # the bag's size is the profile's unless [physics] gives it (checked)
        self.settings = sized_for_bag(settings or PhysicsSettings(), self.profile)
        self.cell = cell or Cell()
        try:
            check_driver_period(self.settings, self.cell.driver_rate_hz)
        except ConfigError as exc:
            # a fresh run is refused before this (check_physics_config); a run
            # made before the check was stepped so, and resumes as it began
            log.warning("%s", exc)
        self.table_z_m = float(self.cell.table_z_m)
        self.table_center_m = (float(table_center_m[0]), float(table_center_m[1]))
        if not 0.0 <= position_range_m <= 0.2:
            raise InvalidValueError("position_range_m", position_range_m, "0 .. 0.2 m")
        if not 0.0 <= yaw_range_rad <= np.pi:
            raise InvalidValueError("yaw_range_rad", yaw_range_rad, "0 .. pi rad")
        self.position_range_m = float(position_range_m)
        self.yaw_range_rad = float(yaw_range_rad)
        lo, hi = (float(v) for v in fold_range_m)
        if not 0.0 <= lo <= hi <= 0.08:
            raise InvalidValueError(
                "fold_range_m", fold_range_m, "0 <= lo <= hi <= 0.08 m"
            )
        self.fold_range_m = (lo, hi)
        origin = (*self.table_center_m, self.table_z_m)
        self.sim = CellSim(self.cell, self.camera, self.settings, bag_origin_m=origin)
        self.model = RobotModel.load(self.cell)
        self.driver = PhysicsDriver(self.sim, model=self.model)
        self.driver.connect()
        self.renderer = PhysicsCamera(self.sim, self.camera)
        self.renderer.check()  # a GL failure now, before any run directory
        self.seed = int(seed)
        self.rng = np.random.default_rng(self.seed)
        self.frame_count = 0
        self.episodes = 0
        self.start_step = 1
        self.pose: dict[str, float] = {}
        self.last_outcome: PhysicsOutcome | None = None
        # the opened set-ups of steps 3 and 4, made once, and step 1's, once
        # per fold level (bagbot.physics.setups)
        self._opened: dict[int, MadeSetUp] = {}
        self._folded: dict[int, MadeSetUp] = {}
        self.fold_lines_m = fold_levels_m(self.fold_range_m, self.settings.fold_levels)
        self.reset(start_step=2)  # the cheap set-up; every run resets before it acts

    # ---------------------------------------------------------------- set-up
    def _pose(self) -> tuple[NDArray[np.float64], float]:
        r = self.position_range_m
        shift = self.rng.uniform(-r, r, size=2)
        yaw = float(self.rng.uniform(-self.yaw_range_rad, self.yaw_range_rad))
        return shift, yaw

    def layout_offsets(
        self,
        start_step: int,
        shift_m: NDArray[np.float64],
        yaw_rad: float,
        fold_v_m: float = 0.0,
    ) -> NDArray[np.float64]:
        """(V, 3) cloth displacements of step ``start_step``'s set-up at a pose.

        Step 1 folds the mouth side over the line ``v = fold_v_m`` (bag frame, m).
        """
        mesh = self.sim.bag
        assert mesh is not None
        local = mesh.points_m.copy()
        if start_step == 1:
            local = local + folded_offsets(mesh, fold_v_m, self.settings.cloth_radius_m)
        placed = local @ yaw_matrix(yaw_rad).T
        placed[:, :2] += shift_m
        return placed - mesh.points_m

    def _mouth_band(self) -> NDArray[np.int64]:
        """The top panel's rim and, mid-mouth, the row below it (what the set-up hand holds).

        Two rows, so that the rim is moved as a strip and keeps its outside up
        (a rim pulled alone past the row below flips over and hides its
        labels). The hand holds at most ``weld_pool`` vertices: the rim's,
        then the second row's from the middle outward.
        """
        mesh = self.sim.bag
        assert mesh is not None
        pts = mesh.points_m
        rim = [int(v) for v in mesh.mouth_top if mesh.top[v]]
        below: list[int] = []
        for v in rim:
            same_u = np.flatnonzero(
                mesh.top
                & (np.abs(pts[:, 0] - pts[v, 0]) < 1e-9)
                & (pts[:, 1] < pts[v, 1])
            )
            below.append(int(same_u[np.argmax(pts[same_u, 1])]))
        room = self.settings.weld_pool - len(rim)
        below.sort(key=lambda v: abs(float(pts[v, 0])))
        return np.array(rim + below[: max(room, 0)], dtype=np.int64)

    def open_mouth(self, yaw_rad: float) -> None:
        """The set-up hand lifts the top panel's rim, pulls it inward and lays it down.

        The rim and the row below it move as one strip, so the rim's labels stay
        face up and the bottom panel's labels show in the gap: the mouth gapes
        (its lengths kept by the physics; the slack of the top panel rucks up
        behind the strip).
        """
        sim, mesh = self.sim, self.sim.bag
        assert mesh is not None
        band = self._mouth_band()
        start = sim.bag_positions()[band]
        hand = start.mean(axis=0)
        sim.data.mocap_pos[sim.hand_mocap] = hand
        sim.forward()
        weld = self.driver.gripper.weld
        weld.attach(band, sim.hand_body)
        sim.wake()
        # a hand's pull is largest mid-mouth and nil at the seams (parabolic)
        u = mesh.points_m[band, 0] / (mesh.width_m / 2)
        w = np.clip(1.0 - u**2, 0.0, 1.0)[:, None]
        inward = np.array([np.sin(yaw_rad), -np.cos(yaw_rad), 0.0])  # toward the bottom
        up = np.array([0.0, 0.0, 1.0])
        s = self.settings
        # lifted clear of the bottom panel first, so friction does not drag it along
        lifted = start + up * s.mouth_lift_m
        pulled = lifted + w * inward * s.mouth_pull_m
        laid = pulled - up * (s.mouth_lift_m - 0.015)
        here = start
        eqs = sim.weld_ids[: len(band)]
        for target in (lifted, pulled, laid):
            n = sim.steps_for(0.3)
            for k in range(1, n + 1):
                sim.model.eq_data[eqs, 3:6] = here + (target - here) * k / n - hand
                sim.step()
            here = target
        weld.release()
        sim.wake()

    def bag_point_m(self, u_m: float, v_m: float) -> tuple[float, float]:
        """Base-frame (x, y), metres, of the flat bag's point (u, v) at this episode's pose.

        ``u`` across the width, ``v`` along the length toward the mouth (bag frame, m).
        """
        yaw = self.pose["yaw_rad"]
        c, s = np.cos(yaw), np.sin(yaw)
        return (
            self.pose["x_m"] + c * u_m - s * v_m,
            self.pose["y_m"] + s * u_m + c * v_m,
        )

    def mouth_centre_m(self, lift_m: float = 0.0) -> tuple[float, float, float]:
        """The labels' centroid, ``lift_m`` above the cloth there (base frame, m)."""
        mesh = self.sim.bag
        assert mesh is not None
        p = self.sim.bag_positions()
        centre = p[mesh.labels].mean(axis=0)
        near = np.linalg.norm(p[:, :2] - centre[:2], axis=1) < 0.04
        top = float(p[near, 2].max()) if near.any() else float(centre[2])
        return (
            float(centre[0]),
            float(centre[1]),
            top + self.settings.cloth_radius_m + lift_m,
        )

    def reset(self, seed: int | None = None, start_step: int = 1) -> None:
        """A new episode at task step 1..4 (see module docstring)."""
        if start_step not in (1, 2, 3, 4):
            raise InvalidValueError("start_step", start_step, "1, 2, 3 or 4")
        if seed is not None:
            self.rng = np.random.default_rng(int(seed))
        shift, yaw = self._pose()
        # drawn after the pose, so steps 2-4 keep the poses of their seeds
        fold = float(self.rng.uniform(*self.fold_range_m)) if start_step == 1 else 0.0
        reused = self.settings.reuse_setups and start_step != 2
        made: MadeSetUp | None = None
        if reused and start_step == 1:
            # the nearest fold level's set-up, made the first time it is drawn
            level = int(np.argmin(np.abs(self.fold_lines_m - fold)))
            fold = float(self.fold_lines_m[level])
            if level not in self._folded:
                self._folded[level] = make_folded_set_up(self, fold)
            made = self._folded[level]
        elif reused:
            if not self._opened:
                self._opened = make_opened_set_ups(self)
            made = self._opened[start_step]
        opened = made is not None and start_step in (3, 4)
        self.clear_cell()
        if made is not None:
            place(self, made, shift, yaw)
        else:
            self.sim.set_bag_offsets(self.layout_offsets(start_step, shift, yaw, fold))
        cx, cy = self.table_center_m[0] + shift[0], self.table_center_m[1] + shift[1]
        half = self.settings.cube_size_m / 2
        self.sim.set_cube(cube_aside_m(self, shift))
        self.driver.set_joint_state(self.model.home_q)
        if start_step in (3, 4) and not opened:
            self.open_mouth(yaw)
        if start_step == 4:
            if opened:
                place_cube(self, self._opened[4], shift, yaw)
            else:
                self.sim.set_cube(self.mouth_centre_m(half))
        if made is None:  # a reused set-up was made settled and at rest
            self.driver.hold(self.settings.settle_s)
            if start_step != 2:
                settle_asleep(self)  # as the reused ones were made
        self.pose = {"x_m": float(cx), "y_m": float(cy), "yaw_rad": yaw}
        if start_step == 1:
            self.pose["fold_v_m"] = fold
        self.start_step = int(start_step)
        self.episodes += 1
        self.last_outcome = None

    def clear_cell(self) -> None:
        """The compiled initial state: no weld, fingers open and touching cloth."""
        self.sim.reset()
        self.driver.gripper.weld.release()
        self.sim.finger_cloth_contacts(True)
        self.sim.set_fingers(1.0)

    # ---------------------------------------------------------------- World
    def observe(self) -> RGBDFrame:
        """Render one RGB-D frame of the overhead camera."""
        self.frame_count += 1
        return self.renderer.frame(timestamp_s=float(self.frame_count))

    def execute(self, plan: Plan) -> ExecutionResult:
        """Run a plan behind the gate on the physics; the bag does what the physics makes of it."""
        history = len(self.driver.gripper.weld.history)
        self.last_outcome = None
        try:
            result = self.driver.execute(plan)
            self.driver.hold(self.settings.settle_s)
        except BagbotError as exc:
            # a diverged physics: what the monitor saw before it stays on record
            self.last_outcome = self._outcome(plan, history, str(exc), None)
            raise
        self.last_outcome = self._outcome(
            plan, history, result.message, result.max_tracking_error_rad
        )
        # resting cloth sinks a few mm into its soft contact; a whole vertex
        # sphere inside the table is cloth the table let in (a physics fault)
        if (  # NaN (no cloth over the table) compares False
            self.last_outcome.bag_bottom_z_m
            < self.table_z_m - self.settings.cloth_radius_m
        ):
            log.warning(
                "cloth left inside the table after %s: the lowest vertex's centre "
                "%.4f m, the table's top %.4f m",
                plan.primary.value,
                self.last_outcome.bag_bottom_z_m,
                self.table_z_m,
            )
        return result

    def _outcome(
        self, plan: Plan, history: int, message: str, tracking_rad: float | None
    ) -> PhysicsOutcome:
        """What the physics made of ``plan`` (tracking None: it did not finish)."""
        tracked = self.driver.last_tracking_rad
        bag = self.sim.bag_positions()
        bag_z = bag[:, 2]
        on_table = bag_z[over_table(bag[:, :2])]
        return PhysicsOutcome(
            primitive=plan.primary.value,
            message=message,
            max_tracking_error_rad=(
                tracking_rad
                if tracking_rad is not None
                else (max(tracked) if tracked else 0.0)
            ),
            table_contacts=[c.to_dict() for c in self.driver.last_contacts],
            welded_vertices=self.driver.gripper.weld.history[history:],
            cube_m=tuple(float(v) for v in self.sim.cube_position()),  # type: ignore[arg-type]
            bag_top_z_m=float(bag_z.max()),
            bag_bottom_z_m=float(on_table.min()) if on_table.size else math.nan,
        )

    def truth(self) -> Truth:
        """The task state as the physics has it (:mod:`bagbot.physics.truth`)."""
        return true_state(self.sim, self.profile, self.table_z_m)

    def info(self) -> dict[str, Any]:
        """JSON-ready description."""
        return {
            "world": self.name,
            "bag": self.profile.name,
            "pose": self.pose,
            "start_step": self.start_step,
            "camera": self.camera.to_dict(),
            "settings": self.settings.to_dict(),
            "sim_time_s": round(self.sim.time_s, 3),
            "physics_steps": self.sim.steps,
            # the set-ups made so far, kept for the run (reuse_setups)
            "made_set_ups": sorted(
                [f"step {k}" for k in self._opened]
                + [f"step 1, fold {self.fold_lines_m[k]:g} m" for k in self._folded]
            ),
        }

    def close(self) -> None:
        """Release the renderer."""
        self.renderer.close()

    # ---------------------------------------------------------------- resume
    def state_dict(self) -> dict[str, Any]:
        """The generator, the counts and the cell; the physics state is re-set at the next set-up."""
        return {
            "rng": self.rng.bit_generator.state,
            "frame_count": self.frame_count,
            "episodes": self.episodes,
            "cell": self._cell_fields(),
        }

    def _cell_fields(self) -> dict[str, Any]:
        """The cell's fields as a checkpoint holds them (JSON's lists for tuples)."""
        return json.loads(json.dumps(self.cell.to_dict()))

    def check_run_state(self, state: Any) -> None:
        """ConfigError when the run that saved ``state`` (its checkpoint's world) had another cell.

        ``bagbot evaluate`` calls it: the run directory records the cell config's
        path, and the file may have changed since. A state without a cell (saved
        before the world recorded it) is taken.
        """
        if isinstance(state, dict) and "cell" in state:
            self._check_same_cell(state["cell"])

    def _check_same_cell(self, saved: Any) -> None:
        """ConfigError naming physics.cell_config when the run started on another cell."""
        if not isinstance(saved, dict):
            raise StateFileError("<world state>", f"cell {saved!r} is not a table")
        now = self._cell_fields()
        # a field the checkpoint lacks (added by a later version) had its
        # default then: a cell file that sets it now is a change
        default = json.loads(json.dumps(Cell().to_dict()))
        changed = [
            f"{key} {saved.get(key, default.get(key))!r} -> {now.get(key)!r}"
            for key in sorted(set(saved) | set(now))
            if saved.get(key, default.get(key)) != now.get(key)
        ]
        if changed:
            path = self.settings.cell_config or "(none: the default cell)"
            raise ConfigError(
                "[physics]",
                f"the run started on another cell than {path} gives now: "
                f"{'; '.join(changed)}; restore that cell or start a new run",
                key="physics.cell_config",
            )

    def load_state_dict(self, data: dict[str, Any]) -> None:
        """Restore :meth:`state_dict`; another cell is a ConfigError, anything else a StateFileError.

        A state without a cell (saved before the world recorded it) is taken.
        """
        extra = set(data) - {"rng", "frame_count", "episodes", "cell"}
        if extra:
            raise StateFileError(
                "<world state>",
                f"not a mujoco world state: unknown keys {sorted(extra)}",
            )
        if "cell" in data:
            self._check_same_cell(data["cell"])
        try:
            rng = np.random.default_rng()
            rng.bit_generator.state = data["rng"]
            self.rng = rng
            self.frame_count = int(data["frame_count"])
            self.episodes = int(data["episodes"])
        except (KeyError, TypeError, ValueError) as exc:
            raise StateFileError(
                "<world state>", f"not a mujoco world state: {exc!r}"
            ) from None
