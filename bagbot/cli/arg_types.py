"""argparse ``type=`` converters for counts and numbers: a bad value is argparse's one-line error.

The benchmarks' flags use them, so ``--ticks 0`` or ``--noise-mm nan`` is
"error: argument --ticks: 0 is not an integer >= 1" and exit 2, not a
traceback or a table of nonsense.
"""

from __future__ import annotations

import argparse
import math
from collections.abc import Callable, Iterable
from typing import Any


def _parsed(text: str, kind: type, what: str) -> Any:
    """``kind(text)``, or argparse's error saying the text is not ``what``."""
    try:
        return kind(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not {what}") from None


def count(low: int = 1, high: int | None = None) -> Callable[[str], int]:
    """A converter to an integer in [low, high] (no upper bound when ``high`` is None)."""
    span = f"in [{low}, {high}]" if high is not None else f">= {low}"

    def convert(text: str) -> int:
        value = _parsed(text, int, f"an integer {span}")
        if value < low or (high is not None and value > high):
            raise argparse.ArgumentTypeError(f"{value} is not an integer {span}")
        return value

    return convert


def number(
    low: float, high: float | None = None, low_open: bool = False
) -> Callable[[str], float]:
    """A converter to a finite float in [low, high] ((low, high] with ``low_open``)."""
    left = "(" if low_open else "["
    span = (
        f"in {left}{low:g}, {high:g}]"
        if high is not None
        else f"{'>' if low_open else '>='} {low:g}"
    )

    def convert(text: str) -> float:
        value = _parsed(text, float, f"a number {span}")
        below = value <= low if low_open else value < low
        if not math.isfinite(value) or below or (high is not None and value > high):
            raise argparse.ArgumentTypeError(f"{text} is not a finite number {span}")
        return value

    return convert


def listed(item: Callable[[str], object]) -> Callable[[str], list]:
    """A converter of a comma-separated list, each item by ``item``; at least one item."""

    def convert(text: str) -> list:
        parts = [p.strip() for p in text.split(",") if p.strip()]
        if not parts:
            raise argparse.ArgumentTypeError(f"{text!r} is no comma-separated list")
        try:
            return [item(p) for p in parts]
        except argparse.ArgumentTypeError as exc:
            raise argparse.ArgumentTypeError(f"in {text!r}: {exc}") from None

    return convert


def one_of(names: Iterable[str], what: str) -> Callable[[str], str]:
    """A converter that takes one of ``names`` (for the items of :func:`listed`)."""
    known = sorted(names)

    def convert(text: str) -> str:
        if text not in known:
            raise argparse.ArgumentTypeError(
                f"{text!r} is not a {what}; expected one of {', '.join(known)}"
            )
        return text

    return convert
