"""Load settings dataclasses from TOML tables, with errors naming the bad key.

Every settings dataclass of the wing keeps its defaults in its own definition;
this module only maps a TOML table onto it (unknown keys, wrong types and
numbers that are not finite or beyond +-1e9 are
:class:`~plugins.errors.ConfigError`).
"""

from __future__ import annotations

import dataclasses
import types
import typing
from collections.abc import Mapping
from pathlib import Path
from typing import Any, TypeVar

from plugins.checks import check_number, read_document
from plugins.errors import ConfigError, InvalidValueError

T = TypeVar("T")

#: Every number of a settings file is finite and within +-this; each settings
#: class narrows its own fields' ranges in its ``__post_init__``.
MAX_MAGNITUDE = 1e9


def read_toml(path: str | Path) -> dict[str, Any]:
    """Parse a TOML file; a missing or broken file is a ConfigError."""
    return read_document(path, "settings file (TOML)", "toml")


def _coerce(value: Any, annotation: Any, source: str, key: str) -> Any:
    """Convert a TOML value to a field's annotated type (tuples, floats, ints)."""
    origin = typing.get_origin(annotation)
    args = typing.get_args(annotation)
    if origin in (typing.Union, types.UnionType):
        if value is None and type(None) in args:
            return None
        inner = [a for a in args if a is not type(None)]
        return _coerce(value, inner[0], source, key) if len(inner) == 1 else value
    if origin is tuple:
        if not isinstance(value, (list, tuple)):
            raise ConfigError(source, f"expected a list, got {value!r}", key)
        if len(args) == 2 and args[1] is Ellipsis:
            return tuple(_coerce(v, args[0], source, key) for v in value)
        if len(args) != len(value):
            raise ConfigError(
                source, f"expected {len(args)} values, got {len(value)}", key
            )
        return tuple(
            _coerce(v, a, source, key) for v, a in zip(value, args, strict=True)
        )
    if annotation is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ConfigError(source, f"expected a number, got {value!r}", key)
        return float(check_number(source, key, value, -MAX_MAGNITUDE, MAX_MAGNITUDE))
    if annotation is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise ConfigError(source, f"expected an integer, got {value!r}", key)
        return check_number(source, key, value, -MAX_MAGNITUDE, MAX_MAGNITUDE, True)
    if annotation is bool:
        if not isinstance(value, bool):
            raise ConfigError(source, f"expected true or false, got {value!r}", key)
        return value
    if annotation is str:
        if not isinstance(value, str):
            raise ConfigError(source, f"expected a string, got {value!r}", key)
        return value
    return value


def from_mapping(cls: type[T], data: Mapping[str, Any], source: str) -> T:
    """Build dataclass ``cls`` from ``data``; unknown keys are a ConfigError."""
    if not isinstance(data, Mapping):
        raise ConfigError(source, f"expected a table, got {data!r}")
    hints = typing.get_type_hints(cls)
    fields = {f.name for f in dataclasses.fields(cls)}  # type: ignore[arg-type]
    unknown = sorted(set(data) - fields)
    if unknown:
        raise ConfigError(
            source,
            f"unknown key(s) {', '.join(unknown)}; known: {', '.join(sorted(fields))}",
            unknown[0],
        )
    kwargs = {k: _coerce(v, hints[k], source, k) for k, v in data.items()}
    try:
        return cls(**kwargs)
    except ConfigError:
        raise
    except InvalidValueError as exc:  # a setting's own check: name the key
        raise ConfigError(source, str(exc), exc.name) from exc
    except (TypeError, ValueError) as exc:
        raise ConfigError(source, str(exc)) from exc


def to_mapping(obj: Any) -> dict[str, Any]:
    """A dataclass as a TOML/JSON-ready dict: tuples become lists, dataclasses tables.

    A field holding None is left out: TOML has no null, and the settings'
    optional fields default to None, so reading the table back restores it.
    """

    def plain(value: Any) -> Any:
        if dataclasses.is_dataclass(value) and not isinstance(value, type):
            return to_mapping(value)
        if isinstance(value, tuple | list):
            return [plain(v) for v in value]
        return value

    return {
        f.name: plain(getattr(obj, f.name))
        for f in dataclasses.fields(obj)
        if getattr(obj, f.name) is not None
    }
