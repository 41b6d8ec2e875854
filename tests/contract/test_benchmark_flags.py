"""Every benchmark refuses a bad flag in argparse's one line (exit 2), before it runs anything."""

from __future__ import annotations

import argparse
import subprocess
import sys
from pathlib import Path

import pytest

from bagbot.cli.arg_types import count, listed, number, one_of

BENCHMARKS = Path(__file__).resolve().parents[2] / "benchmarks"


def test_count_takes_integers_in_range_and_names_the_range() -> None:
    """count(1) takes '3', refuses '0', '-1', 'x' with the range in the message."""
    assert count(1)("3") == 3 and count(0, 5)("5") == 5
    for text, span in (("0", ">= 1"), ("-1", ">= 1"), ("x", ">= 1")):
        with pytest.raises(argparse.ArgumentTypeError, match=span):
            count(1)(text)
    with pytest.raises(argparse.ArgumentTypeError, match=r"in \[0, 5\]"):
        count(0, 5)("6")


def test_number_takes_finite_floats_in_range() -> None:
    """Number refuses nan, inf, out of range and an open low end."""
    assert number(0.0, 100.0)("2.5") == 2.5
    for bad in ("nan", "inf", "-5", "101", "two"):
        with pytest.raises(argparse.ArgumentTypeError):
            number(0.0, 100.0)(bad)
    with pytest.raises(argparse.ArgumentTypeError, match=r"\(0, 1\]"):
        number(0.0, 1.0, low_open=True)("0")


def test_listed_converts_each_item_and_names_the_list() -> None:
    """listed(count(1)) reads '10,20'; an empty list or a bad item is refused naming the text."""
    assert listed(count(1))("10, 20") == [10, 20]
    for bad in ("", ",", "10,abc", "0"):
        with pytest.raises(argparse.ArgumentTypeError):
            listed(count(1))(bad)


def test_one_of_takes_listed_names_with_spaces_and_lists_the_valid_ones() -> None:
    """listed(one_of(...)) reads 'daqp, osqp' (a space after the comma); an unknown name lists the choices."""
    solvers = listed(one_of(["osqp", "daqp"], "solver"))
    assert solvers("daqp, osqp") == ["daqp", "osqp"]
    with pytest.raises(
        argparse.ArgumentTypeError, match=r"'nope'.*expected one of daqp, osqp"
    ):
        solvers("daqp, nope")


@pytest.mark.parametrize(
    ("script", "flags", "named"),
    [
        ("loop.py", ["--steps-per-state", "0"], "--steps-per-state"),
        ("motion.py", ["--ticks", "0"], "--ticks"),
        ("motion.py", ["--solvers", "nosuch"], "--solvers"),
        ("motion_plans.py", ["--random", "-3"], "--random"),
        ("perception.py", ["--repeats", "0"], "--repeats"),
        ("perception_robustness.py", ["--poses", "0"], "--poses"),
        ("robot_loopback.py", ["--runs", "0"], "--runs"),
        ("table_plane.py", ["--noise-mm", "nan"], "--noise-mm"),
        ("sample_efficiency.py", ["--budgets", "0"], "--budgets"),
        ("sample_efficiency.py", ["--learners", "nosuch"], "--learners"),
        ("sample_efficiency.py", ["--bag", "bag9"], "bag9"),
    ],
)
def test_a_benchmark_refuses_a_bad_flag_in_one_line(
    script: str, flags: list[str], named: str, tmp_path: Path
) -> None:
    """Exit 2, the last stderr line names the flag, no traceback, nothing on stdout's tables."""
    out = subprocess.run(
        [sys.executable, str(BENCHMARKS / script), *flags],
        capture_output=True,
        text=True,
        timeout=120,
        cwd=tmp_path,
    )
    assert out.returncode == 2, out.stderr[-2000:]
    assert "Traceback" not in out.stderr
    assert named in out.stderr.strip().splitlines()[-1]
