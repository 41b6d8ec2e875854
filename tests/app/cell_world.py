"""A stand-in for a real world, as far as the loop's perceiver reads it: its cell, profile and camera."""

from __future__ import annotations

import dataclasses

from motion.cell import Cell
from perception.profiles import load_profile


class CellWorld:
    """The attributes of a real world the loop's perceiver reads (a cell config's table)."""

    name = "real"

    def __init__(self, table_z_m: float) -> None:
        box_lo = (0.25, -0.45, max(0.0, table_z_m))
        self.cell = dataclasses.replace(
            Cell(), table_z_m=table_z_m, workspace_min_m=box_lo
        )
        self.profile = load_profile("bag1")
        self.camera = None
