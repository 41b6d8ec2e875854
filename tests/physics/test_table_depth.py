"""Cloth pressed into the table comes back out of its top, never through its bottom.

MuJoCo pushes a body that penetrates a box out through the box's nearest
face. A closing pinch pressed cloth vertices 5-17 mm into the table's top,
and CLOSE+CARRY for a moment up to 238 mm; with a 4 cm table box they left
through its bottom and hung under the table, holding the bag there
(docs/physics-world.md, "The table is deep").
"""

from __future__ import annotations

import logging
from types import SimpleNamespace

import numpy as np
import pytest

pytest.importorskip("mujoco", reason="the [physics] extra (mujoco) is not installed")

from bagbot.physics.scene import (
    TABLE_CENTRE_XY_M,
    TABLE_HALF_DEPTH_M,
    TABLE_HALF_SIZE_M,
    over_table,
)
from bagbot.physics.sim import CellSim
from bagbot.physics.world import PhysicsOutcome, PhysicsWorld
from motion.cell import Cell
from motion.drivers.base import ExecutionResult
from perception.geometry import default_camera
from plugins.states import Primitive

#: How deep the test presses the whole bag into the table, m: past the middle
#: of the 4 cm box the table was (its bottom then the nearer face).
PRESSED_M = 0.03
#: The deepest press measured in the pair tests' tries (CLOSE+CARRY), m.
DEEPEST_PRESS_M = 0.238


@pytest.fixture(scope="module")
def sim() -> CellSim:
    return CellSim(Cell(), default_camera())


def test_the_table_box_is_deeper_than_a_pinch_presses_cloth() -> None:
    """Half the box's depth (where its bottom becomes the nearer face) exceeds the deepest press measured, 238 mm."""
    assert TABLE_HALF_DEPTH_M > DEEPEST_PRESS_M


def test_a_bag_pressed_3_cm_into_the_table_rises_back_out_of_its_top(
    sim: CellSim,
) -> None:
    """The flat bag put 3 cm into the table top: after 0.5 s every vertex is above the top again."""
    sim.reset()
    top = sim.cell.table_z_m
    rest = sim.bag_positions()
    down = np.zeros_like(rest)
    down[:, 2] = top - PRESSED_M - rest[:, 2].min()  # the lying bag, 3 cm lower
    sim.set_bag_offsets(down)
    assert sim.bag_positions()[:, 2].min() == pytest.approx(top - PRESSED_M)
    sim.step(sim.steps_for(0.5))
    z = sim.bag_positions()[:, 2]
    assert z.min() > top, f"lowest vertex {z.min():.3f} m against the top at {top} m"


def lying_world() -> tuple[PhysicsWorld, np.ndarray]:
    """A world whose bag lies in its rest shape, and that shape's vertices (N, 3), m."""
    world = PhysicsWorld(seed=0)
    world.sim.set_bag_offsets(np.zeros((len(world.sim.bag_bodies), 3)))
    return world, world.sim.bag_positions()


def execute_leaving(world: PhysicsWorld, offsets: np.ndarray) -> PhysicsOutcome:
    """A GRASP whose execution is stood in for: its settling leaves the bag at ``offsets``."""
    result = ExecutionResult(success=True, t=np.zeros(0), q=np.zeros((0, 7)))
    world.driver.execute = lambda plan: result  # type: ignore[method-assign]
    world.driver.hold = lambda s: world.sim.set_bag_offsets(offsets)  # type: ignore[method-assign]
    world.execute(SimpleNamespace(primary=Primitive.GRASP))  # type: ignore[arg-type]
    assert world.last_outcome is not None
    return world.last_outcome


def test_cloth_left_inside_the_table_is_reported_and_logged(caplog) -> None:
    """An execution that leaves cloth inside the table: the outcome's bag_bottom_z_m says so, and a warning."""
    world, rest = lying_world()
    top = world.table_z_m
    # as the 4 cm table box let a pinch do: the bag 3 cm inside the table
    inside = np.zeros_like(rest)
    inside[:, 2] = top - PRESSED_M - rest[:, 2].min()
    with caplog.at_level(logging.WARNING, logger="bagbot.physics.world"):
        outcome = execute_leaving(world, inside)
    assert outcome.to_dict()["bag_bottom_z_m"] == pytest.approx(
        top - PRESSED_M, abs=1e-4
    )
    assert any(
        "cloth left inside the table after grasp" in r.getMessage()
        for r in caplog.records
    )
    caplog.clear()
    with caplog.at_level(logging.WARNING, logger="bagbot.physics.world"):
        outcome = execute_leaving(world, np.zeros_like(rest))  # lying on the table
    assert outcome.bag_bottom_z_m > top - world.settings.cloth_radius_m
    assert not any("inside the table" in r.getMessage() for r in caplog.records)


def test_cloth_hanging_past_the_table_edge_is_not_called_inside_it(caplog) -> None:
    """Vertices below the top but beyond the box's footprint: not counted, no warning; none over it gives null."""
    world, rest = lying_world()
    edge_x = TABLE_CENTRE_XY_M[0] + TABLE_HALF_SIZE_M
    # the bag's far half moved past the table's +x edge and 10 cm down
    far = rest[:, 0] > np.median(rest[:, 0])
    hang = np.zeros_like(rest)
    hang[far, 0] = edge_x + 0.05 - rest[far, 0].min()
    hang[far, 2] = -0.10
    assert not over_table((rest + hang)[far, :2]).any()
    assert over_table((rest + hang)[~far, :2]).all()
    with caplog.at_level(logging.WARNING, logger="bagbot.physics.world"):
        outcome = execute_leaving(world, hang)
    assert outcome.bag_bottom_z_m == pytest.approx(rest[~far, 2].min(), abs=1e-6)
    assert not any("inside the table" in r.getMessage() for r in caplog.records)
    gone = np.zeros_like(rest)
    gone[:, 0] = edge_x + 0.05 - rest[:, 0].min()  # the whole bag past the edge
    assert execute_leaving(world, gone).to_dict()["bag_bottom_z_m"] is None
