"""Set-ups made once per run and placed at each episode's pose: the folded bag and the opened ones.

Opening the mouth is 0.9 s of simulated cloth, and the settling after it
(until MuJoCo puts the bag to sleep) a few seconds more; a folded heap creeps
for 1.6-7.5 s before it sleeps. The table is flat and the same everywhere, so
the world makes each set-up once, centred at yaw 0, keeps the result in the
bag's frame (its origin the table centre on the table plane, as
``BagMesh.points_m``) and turns and shifts it to each episode's pose
(``[physics] reuse_setups``): step 1's once per fold level
(``[physics] fold_levels``), steps 3 and 4 once. Step 4's set-up carries the
cube set into the mouth. Each is at rest when MuJoCo found it so
(:func:`settle_asleep`): a placed one then sleeps within a few steps, and
costs next to nothing until the arm brings something to it.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np
from numpy.typing import NDArray

from bagbot.physics.settings import PhysicsSettings
from bagbot.physics.sim import CellSim
from plugins.errors import InvalidValueError

log = logging.getLogger(__name__)


class PhysicsWorld(Protocol):
    """What the set-ups use of :class:`bagbot.physics.world.PhysicsWorld` (no import: no cycle)."""

    settings: PhysicsSettings
    sim: CellSim
    driver: Any
    model: Any
    table_center_m: tuple[float, float]
    table_z_m: float

    def clear_cell(self) -> None:
        """Back to the compiled initial state, fingers open."""

    def layout_offsets(
        self, start_step: int, shift_m: NDArray, yaw_rad: float, fold_v_m: float = 0.0
    ) -> NDArray[np.float64]:
        """(V, 3) cloth displacements of a step's laid-out set-up at a pose, m."""

    def open_mouth(self, yaw_rad: float) -> None:
        """The set-up hand opens the mouth of the bag lying at ``yaw_rad``."""

    def mouth_centre_m(self, lift_m: float = 0.0) -> tuple[float, float, float]:
        """The labels' centroid, ``lift_m`` above the cloth there, m."""


@dataclass(frozen=True)
class MadeSetUp:
    """A made set-up in the bag's frame (yaw 0, no shift): step 1's folded bag, or 3's and 4's opened one.

    Attributes:
        positions_m: (V, 3) cloth vertex positions relative to the bag's origin, m.
        velocities_m_s: (V, 3) their velocities, m/s (zero when made at rest).
        cube_m: (3,) the cube's centre relative to the bag's origin, m; None:
            the cube is not part of it (in steps 1 and 3 it lies aside on the table).
        cube_quaternion: (4,) the cube's orientation (w, x, y, z), with ``cube_m``.
    """

    positions_m: NDArray[np.float64]
    velocities_m_s: NDArray[np.float64]
    cube_m: NDArray[np.float64] | None = None
    cube_quaternion: NDArray[np.float64] | None = None


def yaw_matrix(yaw_rad: float) -> NDArray[np.float64]:
    """(3, 3) rotation by ``yaw_rad`` about the vertical (a bag's pose on the table)."""
    c, s = np.cos(yaw_rad), np.sin(yaw_rad)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def turned_quaternion(
    quaternion_wxyz: NDArray[np.float64], yaw_rad: float
) -> NDArray[np.float64]:
    """(4,) ``quaternion_wxyz`` turned by ``yaw_rad`` about the vertical (the yaw's quaternion times it)."""
    w, x, y, z = (float(v) for v in quaternion_wxyz)
    c, s = np.cos(yaw_rad / 2), np.sin(yaw_rad / 2)  # (c, 0, 0, s) * (w, x, y, z)
    return np.array([c * w - s * z, c * x - s * y, c * y + s * x, c * z + s * w])


def bag_origin_m(world: PhysicsWorld) -> NDArray[np.float64]:
    """(3,) the bag's frame origin in the base frame: the table centre on the table plane, m."""
    return np.array([*world.table_center_m, world.table_z_m])


#: How far the cube lies from the bag's centre toward the robot's right, m (the scene's too).
CUBE_ASIDE_M = 0.33


def cube_aside_m(
    world: PhysicsWorld, shift_m: NDArray | tuple[float, float] = (0.0, 0.0)
) -> tuple[float, float, float]:
    """(3,) the cube's centre, on the table beside the bag shifted by ``shift_m`` (2,), m."""
    cx, cy = world.table_center_m
    half = world.settings.cube_size_m / 2
    return (
        float(cx + shift_m[0]),
        float(cy + shift_m[1] - CUBE_ASIDE_M),
        world.table_z_m + half,
    )


def bag_state(world: PhysicsWorld) -> tuple[NDArray, NDArray]:
    """(V, 3) cloth positions in the bag's frame, m, and velocities, m/s, of one instant."""
    world.sim.forward()  # after a step, positions lag the velocities by one step
    return world.sim.bag_positions() - bag_origin_m(world), world.sim.bag_velocities()


def settle_asleep(world: PhysicsWorld) -> bool:
    """Hold on (arm still) until the bag sleeps, at most ``physics.setup_sleep_s``; whether it does.

    The opened bag (and the folded heap) still creeps at 1-2 mm/s after ``settle_s``, just over the
    sleep tolerance, so it would stay awake through the whole next plan, every
    step paying the cloth's contacts. Asleep, it is at rest: the cloth's
    velocities are zeroed (a placed cube is set at rest by ``set_cube``).
    """
    settings, sim = world.settings, world.sim
    cap_s = settings.setup_sleep_s
    if not settings.sleep or cap_s <= 0:
        return False
    chunk_s = 0.01
    for _ in range(round(cap_s / chunk_s)):
        if sim.bag_asleep():
            break
        world.driver.hold(chunk_s)
    asleep = sim.bag_asleep()
    if asleep:
        sim.zero_bag_velocities()
    else:
        log.debug("the set-up's bag still moves after %.1f s more settling", cap_s)
    return asleep


def make_opened_set_ups(world: PhysicsWorld) -> dict[int, MadeSetUp]:
    """Open the centred bag once: step 3's set-up (settled, at rest) and step 4's (the cube set in, settled).

    Made from the compiled initial state and no random draw, so a resumed run
    makes the same ones.
    """
    half = world.settings.cube_size_m / 2
    aside = cube_aside_m(world)
    log.info("making steps 3 and 4's opened bag once for the run")
    world.clear_cell()
    world.sim.set_bag_offsets(world.layout_offsets(3, np.zeros(2), 0.0))
    world.sim.set_cube(aside)
    world.driver.set_joint_state(world.model.home_q)
    world.open_mouth(0.0)
    just_opened = MadeSetUp(*bag_state(world))
    world.driver.hold(world.settings.settle_s)
    if not settle_asleep(world):
        _kept_awake(world, "step 3's opened bag")
    made = {3: MadeSetUp(*bag_state(world))}
    # step 4 as an episode makes it: the just-opened bag, the cube set into the mouth
    world.clear_cell()
    place(world, just_opened, np.zeros(2), 0.0)
    world.sim.set_cube(aside)
    world.driver.set_joint_state(world.model.home_q)
    world.sim.set_cube(world.mouth_centre_m(half))
    world.driver.hold(world.settings.settle_s)
    if not settle_asleep(world):
        _kept_awake(world, "step 4's opened bag with its cube")
    positions, velocities = bag_state(world)
    made[4] = MadeSetUp(
        positions,
        velocities,
        world.sim.cube_position() - bag_origin_m(world),
        world.sim.cube_quaternion(),
    )
    log.info("made steps 3 and 4's opened bag")
    return made


def make_folded_set_up(world: PhysicsWorld, fold_v_m: float) -> MadeSetUp:
    """Step 1's set-up, centred at yaw 0: the bag folded over ``v = fold_v_m`` (m), settled at rest.

    Made from the compiled initial state and no random draw, so a resumed run
    makes the same one.
    """
    what = f"step 1's folded bag (fold line {fold_v_m:g} m)"
    # the first step that draws a level pays for it: say why that step is long
    log.info("making %s once for the run", what)
    world.clear_cell()
    world.sim.set_bag_offsets(world.layout_offsets(1, np.zeros(2), 0.0, fold_v_m))
    world.sim.set_cube(cube_aside_m(world))  # aside, as placed
    world.driver.set_joint_state(world.model.home_q)
    t0 = world.sim.data.time
    world.driver.hold(world.settings.settle_s)
    if not settle_asleep(world):
        _kept_awake(world, what)
    log.info("made %s in %.1f s of simulated time", what, world.sim.data.time - t0)
    return MadeSetUp(*bag_state(world))


def _kept_awake(world: PhysicsWorld, what: str) -> None:
    """Say that a set-up kept for the whole run did not fall asleep (each placing of it will cost)."""
    if world.settings.sleep and world.settings.setup_sleep_s > 0:
        log.warning(
            "%s did not fall asleep within physics.setup_sleep_s = %g s; it is kept "
            "awake, and each episode placing it pays the cloth's contacts",
            what,
            world.settings.setup_sleep_s,
        )


def fold_levels_m(
    fold_range_m: tuple[float, float], levels: int
) -> NDArray[np.float64]:
    """(levels,) the fold lines a reused step-1 set-up may take, evenly over ``fold_range_m``, m.

    One level is the range's middle. The ends are levels too, so a uniform
    draw over the range takes them half as often as an inner one (3 levels:
    1/4, 1/2, 1/4).
    """
    if levels < 1:
        raise InvalidValueError("levels", levels, "an integer >= 1")
    lo, hi = fold_range_m
    if levels == 1:
        return np.array([(lo + hi) / 2])
    # not linspace: its inner values miss the round figures by an ulp (0.039999...)
    return np.array([lo + (hi - lo) * k / (levels - 1) for k in range(levels)])


def place(
    world: PhysicsWorld, made: MadeSetUp, shift_m: NDArray, yaw_rad: float
) -> None:
    """Put a made set-up's bag at a pose: turned by ``yaw_rad`` about the bag's origin, shifted by ``shift_m`` (2,), m."""
    mesh = world.sim.bag
    assert mesh is not None
    turn = yaw_matrix(yaw_rad)
    placed = made.positions_m @ turn.T
    placed[:, :2] += shift_m
    world.sim.set_bag_offsets(placed - mesh.points_m, made.velocities_m_s @ turn.T)


def place_cube(
    world: PhysicsWorld, made: MadeSetUp, shift_m: NDArray, yaw_rad: float
) -> None:
    """Put a made set-up's cube (step 4's) where :func:`place` puts its bag, at rest."""
    if made.cube_m is None or made.cube_quaternion is None:
        raise InvalidValueError(
            "made", "a set-up without a cube", "step 4's set-up (with its cube)"
        )
    cube = yaw_matrix(yaw_rad) @ made.cube_m + bag_origin_m(world)
    cube[:2] += shift_m
    world.sim.set_cube(cube, turned_quaternion(made.cube_quaternion, yaw_rad))
