"""The run config's ``[perception]``: the perceiver's settings for training and evaluation.

The table holds the keys of :class:`perception.settings.PerceptionSettings`
(``[perception.segmentation]`` its colour thresholds and kernels), the same
table ``bagbot perceive --settings`` reads. Every world that perceives frames
(the real cell, the sim world with ``observer = "perception"``, the MuJoCo
world) builds its perceiver from it. The table plane is the exception: it is
the world's (the real cell's config, which ``bagbot calibrate --table``
measures, or the world's own), so ``table_z_m`` is refused here.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from typing import Any

from perception.settings import PerceptionSettings
from plugins.checks import check_keys
from plugins.errors import ConfigError

SECTION = "perception"
#: Why ``table_z_m`` is not a key of the run config's ``[perception]``.
TABLE_PLANE = (
    "the table plane is the world's, not a perception setting (the real "
    "cell's table_z_m, measured by bagbot calibrate --table)"
)
#: The keys ``[perception]`` takes: the settings' fields but the table plane.
ACCEPTED = frozenset(f.name for f in dataclasses.fields(PerceptionSettings)) - {
    "table_z_m"
}


class PerceptionSection:
    """Reads ``[perception]`` into a :class:`PerceptionSettings`, errors keyed ``perception.<key>``."""

    SECTION = SECTION

    @classmethod
    def from_mapping(
        cls, data: Mapping[str, Any], source: str = "config"
    ) -> PerceptionSettings:
        """The settings of ``data`` (defaults for the keys it leaves out)."""
        if not isinstance(data, Mapping):
            raise ConfigError(
                source, f"[{SECTION}] must be a table, got {data!r}", key=SECTION
            )
        if "table_z_m" in data:
            raise ConfigError(source, TABLE_PLANE, key=f"{SECTION}.table_z_m")
        check_keys(source, SECTION, data, sorted(ACCEPTED))
        try:
            return PerceptionSettings.from_dict(dict(data), source)
        except ConfigError as exc:
            nested = exc.source.endswith("[segmentation]")
            if nested:
                inner = "segmentation" + (f".{exc.key}" if exc.key else "")
            else:
                inner = exc.key or ""
            key = f"{SECTION}.{inner}" if inner else SECTION
            raise ConfigError(source, exc.reason, key=key) from None

    @staticmethod
    def to_dict(settings: PerceptionSettings) -> dict[str, Any]:
        """The table :meth:`from_mapping` reads back (the table plane left out: the world's)."""
        out = settings.to_dict()
        out.pop("table_z_m", None)
        return out
