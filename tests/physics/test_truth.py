"""The physics' measures of the mouth: the gap between the rims against the labels' hull."""

from __future__ import annotations

import numpy as np
import pytest

from bagbot.physics.bag import bag_mesh
from bagbot.physics.truth import mouth_gap_m2


@pytest.fixture
def mesh():
    return bag_mesh(0.35, 0.34, 0.30, 9, 9)


def pulled(mesh, depth_m: float, both: bool) -> np.ndarray:
    """The rest shape with the top rim (and with ``both`` the bottom rim) pulled inward."""
    p = mesh.points_m.copy()
    rims = [mesh.mouth_top, mesh.mouth_bottom] if both else [mesh.mouth_top]
    for rim in rims:
        u = p[rim, 0] / (mesh.width_m / 2)
        p[rim, 1] -= depth_m * np.clip(1 - u**2, 0, 1)
    return p


def test_a_flat_closed_mouth_has_no_gap(mesh) -> None:
    """Lying flat, the two rims coincide in the table plane: no gap."""
    assert mouth_gap_m2(mesh.points_m, mesh.mouth_top, mesh.mouth_bottom) == 0.0


def test_the_top_rim_pulled_inward_opens_the_area_it_sweeps(mesh) -> None:
    """The top rim pulled 5 cm inward (parabolic) gaps 2/3 x 5 cm x the width."""
    gap = mouth_gap_m2(
        pulled(mesh, 0.05, both=False), mesh.mouth_top, mesh.mouth_bottom
    )
    # the parabola sampled at the 9 rim vertices: trapezoid sum of 5 cm (1 - u^2)
    u = np.linspace(-1, 1, 9)
    expected = np.trapezoid(0.05 * (1 - u**2), u * mesh.width_m / 2)
    assert gap == pytest.approx(expected, rel=1e-9)
    assert gap > 0.01


def test_both_rims_moved_together_leave_no_gap(mesh) -> None:
    """Both rims dragged inward together: the mouth moved, but it did not open."""
    gap = mouth_gap_m2(pulled(mesh, 0.05, both=True), mesh.mouth_top, mesh.mouth_bottom)
    assert gap == pytest.approx(0.0, abs=1e-12)


def test_a_cube_flung_off_the_table_is_not_carried() -> None:
    """Success needs the cube with the lifted bag: up, over its footprint, within its height."""
    pytest.importorskip(
        "mujoco", reason="the [physics] extra (mujoco) is not installed"
    )
    from bagbot.physics.settings import PhysicsSettings
    from bagbot.physics.sim import CellSim
    from bagbot.physics.truth import true_state
    from motion.cell import Cell
    from perception.geometry import default_camera
    from perception.profiles import load_profile
    from plugins.states import TaskState

    sim = CellSim(Cell(), default_camera(), PhysicsSettings())
    assert sim.bag is not None
    sim.set_bag_offsets(
        np.tile((0.0, 0.0, 0.30), (len(sim.bag.points_m), 1))
    )  # 30 cm up
    profile, table = load_profile("bag1"), sim.cell.table_z_m
    sim.set_cube((0.55, 0.0, 0.31))  # inside the lifted bag
    assert true_state(sim, profile, table).state is TaskState.SUCCESS
    sim.set_cube((1.1, -1.7, 0.5))  # up, but far from the bag
    assert true_state(sim, profile, table).state is TaskState.FAILURE
    sim.set_cube((0.55, 0.0, table + 0.025))  # left on the table
    assert true_state(sim, profile, table).state is TaskState.FAILURE


def test_a_cube_the_fingers_hold_is_not_bagged() -> None:
    """The lifted bag around a cube against a fingertip: the hand carries it, a failure."""
    pytest.importorskip(
        "mujoco", reason="the [physics] extra (mujoco) is not installed"
    )
    from bagbot.physics.settings import PhysicsSettings
    from bagbot.physics.sim import CellSim
    from bagbot.physics.truth import true_state
    from motion.cell import Cell
    from motion.model import RobotModel
    from perception.geometry import default_camera
    from perception.profiles import load_profile
    from plugins.states import TaskState

    cell = Cell()
    sim = CellSim(cell, default_camera(), PhysicsSettings())
    assert sim.bag is not None
    sim.set_arm(RobotModel.load(cell).home_q)
    tip = sim.data.geom_xpos[min(sim.geoms.fingertips)].copy()
    # the bag lifted to the fingertip's height, centred under it (its centre at x 0.55 m)
    shift = (tip[0] - 0.55, tip[1], tip[2] - 0.02)
    sim.set_bag_offsets(np.tile(shift, (len(sim.bag.points_m), 1)))
    profile, table = load_profile("bag1"), cell.table_z_m
    half = sim.settings.cube_size_m / 2
    sim.set_cube((tip[0], tip[1] + 0.12, tip[2]))  # with the bag, clear of the hand
    sim.step()
    truth = true_state(sim, profile, table)
    assert truth.state is TaskState.SUCCESS and not truth.cube_in_hand, truth.to_dict()
    # against the fingertip's side, at its height: inside the bag's height window
    tip_r = float(sim.model.geom_size[min(sim.geoms.fingertips), 0])
    sim.set_cube((tip[0], tip[1] + half + tip_r - 0.002, tip[2]))
    sim.step()
    truth = true_state(sim, profile, table)
    assert truth.cube_in_hand and truth.state is TaskState.FAILURE, truth.to_dict()
