"""Checks of command-line values made before a command does anything.

Numbers from flags go through :func:`flag_number` (finite, in range, named
by their flag); outputs through :func:`check_output_file` /
:func:`check_output_dir`, which refuse a missing, unwritable or wrong place
before any work starts, so a refused command writes nothing; empty paths and
values are refused by :func:`refuse_empty` naming the flag (every text
flag and argument of the command, found from its parser).
"""

from __future__ import annotations

import argparse
import os
import tempfile
from collections.abc import Iterable, Iterator, Mapping
from contextlib import contextmanager
from pathlib import Path
from typing import Any

from plugins.checks import number_problem
from plugins.errors import FlagUsageError, InvalidValueError

#: The longest file name (one path component) the file systems in use take, bytes.
NAME_MAX_BYTES = 255

#: Flags (by argparse ``dest``) whose empty value means something: ``--bags ''``
#: skips Table 5. Every other text value of every command is refused when blank.
EMPTY_ALLOWED = frozenset({"bags"})


def _actions(
    parser: argparse.ArgumentParser, args: argparse.Namespace
) -> Iterable[argparse.Action]:
    """The parser's actions and, recursively, those of the sub-command ``args`` chose."""
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            chosen = action.choices.get(getattr(args, action.dest, None) or "")
            if chosen is not None:
                yield from _actions(chosen, args)
        else:
            yield action


def refuse_empty(args: argparse.Namespace, parser: argparse.ArgumentParser) -> None:
    """Raise InvalidValueError naming the first flag or argument of ``parser`` given as ''.

    Every text value is checked (a path, a name, a list), so a new flag is
    covered without being listed; :data:`EMPTY_ALLOWED` names the exceptions.
    """
    for action in _actions(parser, args):
        if action.dest in EMPTY_ALLOWED:
            continue
        value = getattr(args, action.dest, None)
        values = value if isinstance(value, list) else [value]
        for item in values:
            if isinstance(item, str) and not item.strip():
                name = (
                    action.option_strings[-1]
                    if action.option_strings
                    else (action.metavar or action.dest)
                )
                raise InvalidValueError(
                    str(name), item, "a non-empty value (an empty one is refused)"
                )


#: The largest seed a run takes (``train.seed``'s range).
MAX_SEED = 2**63 - 1


def flag_number(
    flag: str,
    value: Any,
    low: float,
    high: float,
    low_open: bool = False,
    unit: str = "",
) -> Any:
    """``value`` (None passes) if finite and in [low, high] (``low_open``: (low, high])."""
    if value is None:
        return None
    problem = number_problem(value, low, high, low_open=low_open)
    if problem is not None:
        raise InvalidValueError(flag, value, problem.replace("finite ", "") + unit)
    return value


def flag_int(flag: str, value: Any, low: int, high: int | None = None) -> Any:
    """``value`` (None passes) if an integer in [low, high] (no upper bound: None)."""
    if value is None:
        return None
    problem = number_problem(value, low, high, integer=True)
    if problem is not None:
        raise InvalidValueError(flag, value, problem)
    return value


def comma_list(flag: str, text: str, empty_ok: bool = False) -> tuple[str, ...]:
    """The stripped items of ``A,B,C``; an empty item ("a,,b", "a,"), a repeated one or
    (unless ``empty_ok``) an empty list is an InvalidValueError naming ``flag``.
    """
    if empty_ok and not text.strip():
        return ()
    items = tuple(item.strip() for item in text.split(","))
    if not all(items):
        raise InvalidValueError(
            flag, text, "comma-separated values without an empty one, e.g. a,b"
        )
    repeated = sorted({item for item in items if items.count(item) > 1})
    if repeated:
        raise InvalidValueError(
            flag, text, f"each value once ({', '.join(repeated)} repeated)"
        )
    return items


def comma_ints(flag: str, text: str, low: int = 1) -> tuple[int, ...]:
    """:func:`comma_list` of integers, each >= ``low`` (``--budgets 10,30,50``)."""
    items = comma_list(flag, text)
    try:
        values = tuple(int(item) for item in items)
    except ValueError:
        raise InvalidValueError(
            flag, text, "comma-separated integers, e.g. 10,30,50,100"
        ) from None
    if min(values) < low:
        raise InvalidValueError(flag, text, f"integers >= {low}")
    if len(set(values)) < len(values):  # "10,010" reads as 10 twice
        raise InvalidValueError(flag, text, "each value once")
    return values


def _probe(flag: str, path: str, folder: Path) -> None:
    """Create (and at once drop) a nameless file in ``folder``: can we write there?"""
    try:
        with tempfile.TemporaryFile(dir=folder):
            pass
    except OSError as exc:
        raise InvalidValueError(
            flag, path, f"a place that can be written ({folder}: {exc.strerror or exc})"
        ) from None


def check_output_file(
    flag: str,
    path: str | None,
    suffixes: Iterable[str] = (),
    inputs: Mapping[str, str | None] | None = None,
) -> None:
    """Refuse an output file that cannot be written: bad suffix, a folder, no such folder.

    ``inputs`` (flag: path) are files the command reads: an output naming one
    of them would overwrite it (a captured frame lost), so it is refused.
    """
    if path is None:
        return
    if not path.strip():
        raise InvalidValueError(flag, path, "a file name")
    if len(os.path.basename(path).encode()) > NAME_MAX_BYTES:
        raise InvalidValueError(
            flag, path, f"a file name of at most {NAME_MAX_BYTES} bytes"
        )
    for other, source in (inputs or {}).items():
        if source and _same_file(path, source):
            raise FlagUsageError(
                flag,
                f"names the file {other} reads ({source}); it would be overwritten",
                path,
            )
    # pathlib drops a trailing "/" or "/." ("e.npz/" reads as "e.npz"), so the
    # raw text is checked: such a path names a folder, never a file to write
    if os.path.basename(path) in ("", ".", ".."):
        raise InvalidValueError(
            flag, path, "a file name (the path ends in a folder separator or '.')"
        )
    p = Path(path)
    allowed = tuple(s.lower() for s in suffixes)
    if allowed and p.suffix.lower() not in allowed:
        raise InvalidValueError(
            flag, path, f"a file name ending in {', '.join(allowed)}"
        )
    if p.is_dir():
        raise InvalidValueError(flag, path, "a file name, not a folder")
    parent = p.parent
    if not parent.is_dir():
        what = "is a file" if parent.exists() else "does not exist"
        raise InvalidValueError(
            flag, path, f"a file to write in an existing folder ({parent} {what})"
        )
    _probe(flag, path, parent)


def _same_file(a: str, b: str) -> bool:
    try:
        return os.path.samefile(a, b)
    except OSError:  # one does not exist (yet): compare where they would be
        return Path(a).resolve() == Path(b).resolve()


def check_output_dir(flag: str, path: str | None) -> None:
    """Refuse an output folder that is a file, lies under a file or cannot be created."""
    if path is None:
        return
    if not path.strip():
        raise InvalidValueError(flag, path, "a folder name")
    p = Path(path)
    existing = p
    while not existing.exists() and existing != existing.parent:
        existing = existing.parent
    if not existing.is_dir():
        raise InvalidValueError(flag, path, f"a folder ({existing} is a file)")
    _probe(flag, path, existing)


#: The planner's parameters by the flag that sets them (``dry-run``, ``execute``).
PLANNER_FLAGS = {
    "at_m": "--at",
    "at_m z": "--at (its z)",
    "to_m": "--to",
    "to_m z": "--to (its z)",
    "height_m": "--height",
}


@contextmanager
def named_by_flag(names: Mapping[str, str] = PLANNER_FLAGS) -> Iterator[None]:
    """Re-raise a library's InvalidValueError about one of ``names`` under the flag that set it.

    The planner names its own parameters (``height_m=None is invalid``); on the
    command line the user gave ``--height``, so the one line names that.
    """
    try:
        yield
    except InvalidValueError as exc:
        flag = names.get(exc.name)
        if flag is None:
            raise
        raise InvalidValueError(flag, exc.value, exc.expected) from None


def check_point_flags(args: argparse.Namespace, first: Any, second: Any) -> None:
    """The point flags a primitive (pair) takes: a lone LIFT only --height, the others --at.

    ``dry-run`` and ``execute`` share it, so neither takes a point it would ignore.
    """
    from plugins.states import Primitive

    if first is Primitive.LIFT and second is None:
        # a lone LIFT goes straight up where the TCP is: a point's x, y would be ignored
        for flag, value in (("--at", args.at), ("--to", args.to)):
            if value is not None:
                raise FlagUsageError(
                    flag,
                    "cannot be given with lift alone (it lifts straight up at the "
                    "current TCP; give --height H, or grasp+lift --at X,Y,Z --height H)",
                    value,
                )
        if args.height is None:
            raise FlagUsageError(
                "--height",
                "is missing: lift alone needs --height H (metres above the table)",
            )
    elif args.at is None:
        raise FlagUsageError(
            "--at", f"is missing: {args.primitive} needs a point X,Y,Z in metres"
        )


def refuse_height_with_to(second: Any, height: Any, to: Any) -> None:
    """A LIFT takes --height or a lift point --to, not both (the planner would drop --to)."""
    from plugins.states import Primitive

    if second is Primitive.LIFT and height is not None and to is not None:
        raise FlagUsageError(
            "--to",
            "cannot be given with --height: LIFT takes one of them "
            "(--height H above the table, or a lift point --to X,Y,Z)",
            to,
        )


def plot_suffixes() -> tuple[str, ...]:
    """The file suffixes matplotlib's Agg canvas can write (".png", ".pdf", ...)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    return tuple(f".{k}" for k in FigureCanvasAgg(Figure()).get_supported_filetypes())


def camera_options(pairs: list[str]) -> dict[str, Any]:
    """``--camera-option KEY=VALUE`` pairs as the camera factory's keywords (digits become ints)."""
    out: dict[str, Any] = {}
    for pair in pairs:
        key, sep, value = pair.partition("=")
        if not sep or not key.strip():
            raise InvalidValueError("--camera-option", pair, "KEY=VALUE")
        out[key.strip()] = int(value) if value.strip().isdigit() else value
    return out
