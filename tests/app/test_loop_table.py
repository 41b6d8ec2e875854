"""The loop's perception stands on the world's table plane, not on a default of 0."""

from __future__ import annotations

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))

from cell_world import CellWorld

from bagbot.config import RunConfig
from bagbot.pipeline import Loop
from bagbot.sim.world import SimWorld


def test_the_perceiver_takes_the_cells_table_height() -> None:
    """A real cell's table_z_m (as bagbot calibrate --table writes it) reaches perception."""
    for z in (0.0, 0.04, -0.012):
        assert Loop(RunConfig(), CellWorld(z)).perceiver.settings.table_z_m == z


def test_the_sim_world_keeps_its_own_table() -> None:
    """The sim world has no cell config: its own table height is used."""
    world = SimWorld(seed=3)
    loop = Loop(RunConfig(), world)
    assert loop.perceiver.settings.table_z_m == world.table_z_m
