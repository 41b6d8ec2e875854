"""The cloth's air drag: a force along each triangle's normal, none in its plane, none at rest."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("mujoco", reason="the [physics] extra (mujoco) is not installed")

from bagbot.physics.settings import PhysicsSettings
from bagbot.physics.sim import AIR_DENSITY_KG_M3, CellSim
from motion.cell import Cell
from perception.geometry import default_camera


def flat_bag(air_drag: float, lift_m: float = 0.0, planar: bool = False) -> CellSim:
    """The bag lying flat, ``lift_m`` above the table, at rest.

    ``planar`` puts every vertex in one horizontal plane, for the force alone
    (not to be stepped: the panels overlap). The rest shape is not quite
    planar: the top panel lies a cloth's thickness up, its seams shared.
    """
    sim = CellSim(Cell(), default_camera(), PhysicsSettings(air_drag=air_drag))
    assert sim.bag is not None
    z = sim.bag.points_m[:, 2]
    offsets = np.zeros((len(sim.bag_bodies), 3))
    offsets[:, 2] = lift_m - (z - z.min()) * planar
    sim.set_bag_offsets(offsets)
    return sim


def bag_velocity(sim: CellSim) -> np.ndarray:
    """(V, 3) view of the cloth vertices' velocities, m/s."""
    a = sim.bag_dof0
    return sim.data.qvel[a : a + 3 * len(sim.bag_bodies)].reshape(-1, 3)


def applied(sim: CellSim) -> np.ndarray:
    """(V, 3) forces the drag put on the cloth vertices, N."""
    a = sim.bag_dof0
    return sim.data.qfrc_applied[a : a + 3 * len(sim.bag_bodies)].reshape(-1, 3)


def test_a_flat_bag_falling_takes_the_drag_of_both_panels_areas() -> None:
    """Falling flat at 2 m/s: -0.5 rho C_d (2 A) v^2 upward, A one panel's area."""
    sim = flat_bag(0.8, planar=True)
    bag_velocity(sim)[:] = (0.0, 0.0, -2.0)
    sim._air_drag()
    total = applied(sim).sum(axis=0)
    s = sim.settings
    area = s.bag_width_m * s.bag_length_m
    want = 0.5 * AIR_DENSITY_KG_M3 * 0.8 * (2 * area) * 2.0**2
    assert total[2] == pytest.approx(want, rel=1e-6)
    assert np.abs(total[:2]).max() < 1e-9 * want


def test_a_flat_bag_sliding_in_its_plane_takes_no_drag() -> None:
    """Moving along the table plane, the sheet's normal velocity is nil: no force."""
    sim = flat_bag(0.8, planar=True)
    bag_velocity(sim)[:] = (1.5, -0.7, 0.0)
    sim._air_drag()
    assert np.abs(applied(sim)).max() < 1e-12


def test_the_drag_grows_with_the_square_of_the_speed() -> None:
    """Three times as fast, nine times the force."""
    forces = []
    for v in (0.5, 1.5):
        sim = flat_bag(1.0, planar=True)
        bag_velocity(sim)[:] = (0.0, 0.0, v)
        sim._air_drag()
        forces.append(applied(sim).sum(axis=0)[2])
    assert forces[1] / forces[0] == pytest.approx(9.0, rel=1e-9)
    assert forces[0] < 0.0  # rising, pushed down


def test_a_bag_at_rest_takes_no_force_and_still_falls_asleep() -> None:
    """No velocity, no applied force; the settled bag sleeps as without air."""
    sim = flat_bag(1.0)
    sim.step(sim.steps_for(1.0))
    assert np.abs(applied(sim)).max() < 1e-6
    tree = int(sim.model.body_treeid[sim.bag_bodies[0]])
    assert not sim.data.tree_awake[tree]


def test_a_dropped_bag_falls_slower_with_air_than_without() -> None:
    """Dropped flat from 0.5 m: free fall without air, braked below terminal speed with it."""
    speeds = {}
    for cd in (0.0, 0.8):
        sim = flat_bag(cd, lift_m=0.5)
        sim.step(sim.steps_for(0.3))
        speeds[cd] = -float(bag_velocity(sim)[:, 2].mean())
    assert speeds[0.0] == pytest.approx(9.81 * 0.3, rel=0.02)
    s = sim.settings  # the sizes decided (Bag 1's)
    terminal = np.sqrt(
        s.bag_mass_kg
        * 9.81
        / (0.5 * AIR_DENSITY_KG_M3 * 0.8 * 2 * s.bag_width_m * s.bag_length_m)
    )
    assert speeds[0.8] < 0.9 * speeds[0.0]
    assert speeds[0.8] < terminal


def test_a_vertex_slower_than_1_cm_s_takes_no_drag_and_the_others_do() -> None:
    """One vertex nearly at rest in a falling sheet: no force on it, the rest braked."""
    sim = flat_bag(1.0, planar=True)
    v = bag_velocity(sim)
    v[:] = (0.0, 0.0, -2.0)
    v[7] = (0.0, 0.0, -0.005)
    sim._air_drag()
    f = applied(sim)
    assert not f[7].any()
    others = np.delete(f, 7, axis=0)
    assert (others[:, 2] > 0.0).all()
