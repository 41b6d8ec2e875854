"""Shared checks of what is read from files: numbers, vectors, and the files themselves.

Every wing reads settings from TOML or JSON files; every number read there
goes through :func:`check_number` (or :func:`check_vector`), so "finite, in
range, the right type" is decided in one place. A settings section (one TOML
table as a frozen dataclass) subclasses :class:`Section`, which builds it from
a mapping, refuses unknown keys by name and writes it back as a dict. :func:`read_document` reads
and parses a file, and turns every way it can fail (missing, a folder,
unreadable, not UTF-8, not TOML/JSON, not a table) into one
:class:`~plugins.errors.ConfigError` naming the file.
"""

from __future__ import annotations

import dataclasses
import json
import logging
import math
import numbers
import stat
import tomllib
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any, Self

from plugins.errors import ConfigError, InvalidValueError

log = logging.getLogger(__name__)


def number_problem(
    value: Any,
    low: float | None,
    high: float | None,
    integer: bool = False,
    low_open: bool = False,
) -> str | None:
    """None if ``value`` is a finite number in [low, high], else what was expected.

    ``low_open`` makes the lower bound exclusive, (low, high]; ``integer``
    asks for an integer; a bound of None is no bound. Booleans and strings
    are never numbers. The one place that decides what a number read from a
    file must be.
    """
    ok = isinstance(value, numbers.Real) and not isinstance(value, bool)
    if ok and integer:
        ok = isinstance(value, numbers.Integral)
    if ok:
        # an integer is compared exactly: as a float, 2**63 - 1 rounds up past itself
        number = int(value) if isinstance(value, numbers.Integral) else float(value)
        above = low is None or (number > low if low_open else number >= low)
        finite = isinstance(number, int) or math.isfinite(number)  # no int overflows
        ok = finite and above and (high is None or number <= high)
    if ok:
        return None
    kind = "an integer" if integer else "a finite number"
    lo, hi = _bound(low), _bound(high)
    if low is not None and high is not None:
        return f"{kind} in {'(' if low_open else '['}{lo}, {hi}]"
    if low is not None:
        return f"{kind} {'>' if low_open else '>='} {lo}"
    if high is not None:
        return f"{kind} <= {hi}"
    return kind


def _bound(bound: float | None) -> str:
    """A range's bound as written: an integer in full (a seed's 2**63 - 1), else %g."""
    if isinstance(bound, numbers.Integral):
        return str(int(bound))
    return f"{bound:g}" if bound is not None else ""


def shown(value: Any) -> str:
    """``value`` as it is written in a TOML file: true, "text", [1, 2], nan."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, str):
        return json.dumps(value, ensure_ascii=False)
    if isinstance(value, numbers.Integral):
        return str(int(value))
    if isinstance(value, numbers.Real):
        f = float(value)
        return (
            ("nan" if math.isnan(f) else ("inf" if f > 0 else "-inf"))
            if not math.isfinite(f)
            else repr(f)
        )
    if isinstance(value, list | tuple):
        return "[" + ", ".join(shown(v) for v in value) + "]"
    if isinstance(value, Mapping):
        return "{" + ", ".join(f"{k} = {shown(v)}" for k, v in value.items()) + "}"
    return repr(value)


def check_number(
    source: str,
    key: str,
    value: Any,
    low: float,
    high: float,
    integer: bool = False,
    low_open: bool = False,
) -> Any:
    """``value`` if :func:`number_problem` finds none, else ConfigError naming ``key``.

    Returns the value unchanged (an int stays an int).
    """
    problem = number_problem(value, low, high, integer, low_open)
    if problem:
        raise ConfigError(source, f"{shown(value)} is not {problem}", key=key)
    return value


def expect_number(
    name: str,
    value: Any,
    low: float | None = None,
    high: float | None = None,
    integer: bool = False,
    low_open: bool = False,
    what: str = "",
) -> Any:
    """Like :func:`check_number`, for a dataclass's own check: InvalidValueError naming ``name``.

    ``what`` says what the number is ("a focal length in pixels").
    """
    problem = number_problem(value, low, high, integer, low_open)
    if problem:
        raise InvalidValueError(name, value, f"{what}: {problem}" if what else problem)
    return value


def expect_float(
    name: str,
    value: Any,
    low: float | None = None,
    high: float | None = None,
    low_open: bool = False,
) -> float:
    """:func:`expect_number` as a float (a hyperparameter's check: int 1 becomes 1.0)."""
    return float(expect_number(name, value, low, high, low_open=low_open))


def check_vector(
    source: str, key: str, value: Any, size: int, low: float, high: float
) -> tuple[float, ...]:
    """A tuple of ``size`` finite numbers in [low, high] (a list or tuple), else ConfigError."""
    if isinstance(value, str | bytes) or not isinstance(value, Sequence):
        raise ConfigError(
            source, f"{shown(value)} is not a list of {size} numbers", key=key
        )
    if len(value) != size:
        raise ConfigError(
            source, f"{shown(value)} has {len(value)} values, expected {size}", key=key
        )
    for v in value:
        try:
            check_number(source, key, v, low, high)
        except ConfigError:
            raise ConfigError(
                source,
                f"{shown(value)}: {shown(v)} is not a number in [{low:g}, {high:g}]",
                key=key,
            ) from None
    return tuple(float(v) for v in value)


def _a(what: str) -> str:
    """``what`` with its indefinite article ("an intrinsics file")."""
    return f"{'an' if what[:1].lower() in 'aeiou' else 'a'} {what}"


#: The largest settings document read, bytes (a config is a few kB; /dev/zero is endless).
MAX_DOCUMENT_BYTES = 64 * 1024 * 1024


def kept_absolute(path: str) -> str:
    """``path`` made absolute against the current folder ("" stays "").

    Settings that name a file keep it so: a run directory records the file
    the run started with, and a resume or evaluate from another folder reads
    that file, not one of the same relative name there.
    """
    return str(Path(path).expanduser().absolute()) if path else path


def read_text(path: str | Path, what: str = "file") -> str:
    """The UTF-8 text of ``path``; every failure is a ConfigError naming the file.

    Only a regular file of at most :data:`MAX_DOCUMENT_BYTES` is read: a FIFO
    would block, and a device such as /dev/zero never ends.
    """
    p = Path(path)
    if str(path) == "":
        raise ConfigError(what, "the path is empty: give a file name")
    try:
        info = p.stat()
        if stat.S_ISDIR(info.st_mode):
            raise IsADirectoryError(str(p))
        if not stat.S_ISREG(info.st_mode):
            raise ConfigError(
                str(p),
                f"is not a regular file (a FIFO or a device), expected {_a(what)}",
            )
        if info.st_size > MAX_DOCUMENT_BYTES:
            raise ConfigError(
                str(p),
                f"{info.st_size} bytes is too large for {_a(what)} "
                f"(at most {MAX_DOCUMENT_BYTES})",
            )
        data = p.read_bytes()
    except FileNotFoundError:
        raise ConfigError(str(p), f"cannot read: {what} not found") from None
    except IsADirectoryError:
        raise ConfigError(str(p), f"is a folder, expected {_a(what)}") from None
    except OSError as exc:
        raise ConfigError(str(p), f"cannot read: {exc.strerror or exc}") from None
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise ConfigError(
            str(p), f"not UTF-8 text (byte {exc.start}), expected {_a(what)}"
        ) from None


def _unique_keys(pairs: list[tuple[str, Any]]) -> dict[str, Any]:
    """A JSON object whose keys are each given once (TOML refuses a repeat too)."""
    out: dict[str, Any] = {}
    for key, value in pairs:
        if key in out:  # json.loads would keep the last one silently
            raise ValueError(f"the key {key!r} is given twice in one object")
        out[key] = value
    return out


def json_loads(data: str | bytes) -> Any:
    """``json.loads``; a document nested too deeply, or an object with a key twice, is a ValueError.

    Python's parsers recurse per level of nesting: ``[[[...]]]`` 100 000 deep
    raised RecursionError, which every reader's ``except ValueError`` missed.
    A repeated key would keep its last value without a word.
    """
    try:
        return json.loads(data, object_pairs_hook=_unique_keys)
    except RecursionError:
        raise ValueError("nested too deeply") from None


def toml_loads(text: str) -> dict[str, Any]:
    """``tomllib.loads``; a document nested too deeply is a TOMLDecodeError (a ValueError)."""
    try:
        return tomllib.loads(text)
    except RecursionError:
        raise tomllib.TOMLDecodeError("nested too deeply") from None


def read_document(
    path: str | Path, what: str = "file", fmt: str | None = None
) -> dict[str, Any]:
    """Read and parse a TOML or JSON file (by ``fmt`` or its suffix) whose top level is a table."""
    p = Path(path)
    text = read_text(p, what)
    fmt = fmt or ("json" if p.suffix.lower() == ".json" else "toml")
    try:
        data = json_loads(text) if fmt == "json" else toml_loads(text)
    except ValueError as exc:  # JSONDecodeError and TOMLDecodeError both are
        first = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        raise ConfigError(
            str(p), f"not valid {fmt.upper()} ({first}), expected {_a(what)}"
        ) from None
    if not isinstance(data, dict):
        raise ConfigError(
            str(p), f"the document is a {type(data).__name__}, expected a table"
        )
    return data


def renamed_keys(
    data: dict[str, Any], renamed: dict[str, str], source: str
) -> dict[str, Any]:
    """``data`` with each deprecated key of ``renamed`` read under its new name.

    Logs one warning per old key naming the new one; a table with both the old
    and the new key is a ConfigError naming the old one.
    """
    out = dict(data)
    for old, new in renamed.items():
        if old not in out:
            continue
        if new in out:
            raise ConfigError(
                source, f"{old!r} is the old name of {new!r}: give {new!r} only", old
            )
        log.warning(
            "%s: the key %r is deprecated, read as %r: rename it", source, old, new
        )
        out[new] = out.pop(old)
    return out


def check_table(source: str, key: str, value: Any) -> dict[str, Any]:
    """``value`` if it is a table (a dict), else ConfigError naming ``key``."""
    if not isinstance(value, dict):
        raise ConfigError(source, f"{value!r} is not a table", key=key)
    return value


def check_choice(source: str, key: str, value: Any, choices: tuple[str, ...]) -> None:
    """Raise ConfigError naming ``key`` unless ``value`` is one of ``choices``."""
    if value not in choices:
        raise ConfigError(
            source, f"{value!r} is not one of {', '.join(choices)}", key=key
        )


def check_keys(
    source: str, section: str, data: Mapping[str, Any], accepted: Sequence[str]
) -> None:
    """Raise ConfigError naming ``section.key`` for the first key of ``data`` not accepted."""
    for key in data:
        if key not in accepted:
            raise ConfigError(
                source,
                f"unknown key in [{section}]; accepted: {', '.join(accepted)}",
                key=f"{section}.{key}",
            )


class Section:
    """Shared TOML/dict plumbing of the settings dataclasses."""

    SECTION = ""

    @classmethod
    def from_mapping(cls, data: Mapping[str, Any], source: str = "config") -> Self:
        """Build from a mapping; unknown keys are a ConfigError."""
        if not isinstance(data, Mapping):
            raise ConfigError(source, f"[{cls.SECTION}] must be a table")
        names = [f.name for f in dataclasses.fields(cls)]  # type: ignore[arg-type]
        check_keys(source, cls.SECTION, data, names)
        values = dict(data)
        for key, value in list(values.items()):
            if isinstance(value, list):
                values[key] = tuple(value)
        try:
            return cls(**values)
        except ConfigError as exc:
            raise ConfigError(source, exc.reason, key=exc.key) from None

    def to_dict(self) -> dict[str, Any]:
        """JSON/TOML-ready dict (tuples become lists)."""
        out: dict[str, Any] = {}
        for f in dataclasses.fields(self):  # type: ignore[arg-type]
            value = getattr(self, f.name)
            out[f.name] = list(value) if isinstance(value, tuple) else value
        return out
