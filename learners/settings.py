"""Learner settings: one frozen dataclass of hyperparameters per learner, loadable from TOML.

Every learner's settings derive from :class:`LearnerSettings` (which holds the
``seed``); a subclass lists its hyperparameters with their defaults and
checks them in ``validate``. A learner is built from a settings object, from
keyword overrides (what a registry factory is called with), or both.
"""

from __future__ import annotations

import dataclasses
import numbers
import tomllib
from collections.abc import Mapping
from pathlib import Path
from typing import Any, Self

from plugins.checks import expect_float, toml_loads
from plugins.errors import ConfigError, InvalidValueError

#: The hyperparameter check, kept under the name learners written against this
#: module import (it is :func:`plugins.checks.expect_float`).
check_number = expect_float


@dataclasses.dataclass(frozen=True)
class LearnerSettings:
    """Settings every learner has; subclasses add their hyperparameters.

    Attributes:
        seed: Seed of the learner's random generator; None draws fresh entropy.
    """

    seed: int | None = None

    def __post_init__(self) -> None:
        if self.seed is not None and (
            not isinstance(self.seed, numbers.Integral)
            or isinstance(self.seed, bool)
            or self.seed < 0
        ):
            raise InvalidValueError("seed", self.seed, "None or an integer >= 0")
        self.validate()

    def validate(self) -> None:
        """Check and normalise the fields (subclasses extend it)."""

    def _set(self, name: str, value: Any) -> None:
        """Normalise a field of the frozen dataclass during validation."""
        object.__setattr__(self, name, value)

    @classmethod
    def field_names(cls) -> tuple[str, ...]:
        """The accepted setting names."""
        return tuple(f.name for f in dataclasses.fields(cls))

    @classmethod
    def from_mapping(cls, data: Mapping[str, Any], source: str = "settings") -> Self:
        """Build from a mapping (a TOML table); unknown keys are a ConfigError."""
        names = cls.field_names()
        for key in data:
            if key not in names:
                raise ConfigError(
                    source, f"unknown setting; accepted: {', '.join(names)}", key=key
                )
        return cls(**dict(data))

    @classmethod
    def from_toml(cls, path: str | Path, table: str | None = None) -> Self:
        """Read the settings from a TOML file, optionally from one ``table``."""
        path = Path(path)
        try:
            data: Any = toml_loads(path.read_text(encoding="utf-8"))
        except (OSError, UnicodeDecodeError, tomllib.TOMLDecodeError) as exc:
            raise ConfigError(str(path), str(exc)) from exc
        for part in table.split(".") if table else ():
            data = data.get(part) if isinstance(data, dict) else None
            if not isinstance(data, dict):
                raise ConfigError(str(path), f"no table [{table}]")
        return cls.from_mapping(data, source=str(path))

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready form."""
        return dataclasses.asdict(self)


def build_settings(
    cls: type[LearnerSettings],
    settings: LearnerSettings | None,
    overrides: Mapping[str, Any],
) -> LearnerSettings:
    """``settings`` (or the defaults) with keyword ``overrides`` applied."""
    if settings is not None and not isinstance(settings, cls):
        raise InvalidValueError("settings", settings, f"a {cls.__name__} or None")
    names = cls.field_names()
    for key, value in overrides.items():
        if key not in names:
            raise InvalidValueError(
                key, value, f"one of the settings {', '.join(names)}"
            )
    base = settings if settings is not None else cls()
    return dataclasses.replace(base, **overrides) if overrides else base
