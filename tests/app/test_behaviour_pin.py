"""Behaviour pin: a fixed-seed training run's step log and dry-run JSON reports equal golden files.

The golden files under ``tests/data/golden/`` were recorded from main before
the issue-12 refactor. A refactor must leave them equal, apart from the fields
it renames (listed in :data:`RENAMED`, mapped explicitly) and the wall-clock
``timings_ms`` of each step record (the one field that differs between two
runs of the same code): the same keys, lists, strings, integers and booleans,
and every float within :data:`FLOAT_REL_TOL` of the golden one. Floats are not
compared to the byte because their last digits depend on the CPU the run is
on (seen: a golden recorded on one machine and re-run on another differed in
the 14th-16th significant digit, in FK and the TOPP-RA times, and nowhere else).

Regenerate them, after a change that is meant to change behaviour, with::

    .venv/bin/python tests/app/test_behaviour_pin.py --write
"""

from __future__ import annotations

import contextlib
import io
import json
import math
import sys
import tempfile
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest

GOLDEN = Path(__file__).resolve().parents[1] / "data" / "golden"

#: The fixed-seed training run: rendered RGB-D, perception, planning and dry-run on the model.
TRAIN_ARGS = ["--seed", "3", "--steps-per-state", "3"]

#: Dry-run requests, one per primitive pair (name -> CLI arguments after ``dry-run``).
DRY_RUNS: dict[str, list[str]] = {
    "grasp_lift": ["grasp+lift", "--at", "0.55,0.0,0.02", "--height", "0.25"],
    "scratch_drag": ["scratch+drag", "--at", "0.5,-0.1,0.01", "--to", "0.62,0.1,0.01"],
    "pick_place": [
        "pick+place",
        "--at",
        "0.55,0.05,0.03",
        "--to",
        "0.6,-0.1,0.05",
        "--joint-velocity-scale",
        "0.4",
    ],
    "close_carry": ["close+carry", "--at", "0.55,0.0,0.02", "--to", "0.5,0.2,0.3"],
}

#: Fields renamed since the golden files were recorded: (file kind, old dotted path) -> new
#: dotted path. The golden's value is moved to the new name before the comparison.
RENAMED: dict[tuple[str, str], str] = {
    # issue 12: the cell's speed scale says what it scales
    ("dry_run", "cell.speed_scale"): "cell.joint_velocity_scale",
}

#: Per-step wall-clock timings: the only field of a step record that differs run to run.
WALL_CLOCK_FIELDS = ("timings_ms",)


#: Relative tolerance of a float against its golden value (see the module docstring).
FLOAT_REL_TOL = 1e-9


def first_difference(got: Any, want: Any, path: str = "") -> str | None:
    """The dotted path of the first difference of two JSON values, or None if they agree.

    Floats agree within FLOAT_REL_TOL (relative, with 1e-12 absolute near zero);
    everything else, types included, must be equal.
    """
    if isinstance(want, float) or isinstance(got, float):
        ok = (
            isinstance(got, int | float)
            and isinstance(want, int | float)
            and not isinstance(got, bool)
            and not isinstance(want, bool)
            and math.isclose(got, want, rel_tol=FLOAT_REL_TOL, abs_tol=1e-12)
        )
        return None if ok else f"{path or '.'}: {got!r} != {want!r}"
    if isinstance(want, dict) and isinstance(got, dict):
        if list(got) != list(want):
            return f"{path or '.'}: keys {list(got)} != {list(want)}"
        for key in want:
            found = first_difference(got[key], want[key], f"{path}.{key}")
            if found:
                return found
        return None
    if isinstance(want, list) and isinstance(got, list):
        if len(got) != len(want):
            return f"{path or '.'}: {len(got)} items != {len(want)}"
        for k, (a, b) in enumerate(zip(got, want, strict=True)):
            found = first_difference(a, b, f"{path}[{k}]")
            if found:
                return found
        return None
    if type(got) is not type(want) or got != want:
        return f"{path or '.'}: {got!r} != {want!r}"
    return None


def _dump(record: Any) -> str:
    """The step log's own serialisation (bagbot.runlog): sorted keys, no spaces."""
    return json.dumps(record, sort_keys=True, separators=(",", ":"))


def _rename(kind: str, data: dict[str, Any]) -> dict[str, Any]:
    """Rename each renamed field of ``kind`` in place: same table, same position."""
    for (k, old), new in RENAMED.items():
        if k != kind:
            continue
        *parents, old_leaf = old.split(".")
        *new_parents, new_leaf = new.split(".")
        assert parents == new_parents, "a renamed field stays in its table"
        node = data
        for part in parents:
            node = node.get(part, {}) if isinstance(node, dict) else {}
        if not isinstance(node, dict) or old_leaf not in node:
            continue
        items = [(new_leaf if key == old_leaf else key, v) for key, v in node.items()]
        node.clear()
        node.update(items)
    return data


def train_log_lines() -> list[str]:
    """The step log of the fixed-seed run, one JSON line per record, without wall-clock fields."""
    from bagbot.cli.main import main

    with tempfile.TemporaryDirectory() as tmp:
        run_dir = Path(tmp) / "run"
        with contextlib.redirect_stdout(io.StringIO()):
            code = main(["train", *TRAIN_ARGS, "--run-dir", str(run_dir), "--json"])
        assert code == 0, f"bagbot train exited {code}"
        lines = []
        for line in (run_dir / "steps.jsonl").read_text().splitlines():
            record = json.loads(line)
            for name in WALL_CLOCK_FIELDS:
                record.pop(name, None)
            lines.append(_dump(record))
    return lines


def dry_run_text(name: str) -> str:
    """The ``bagbot dry-run --json`` report of the request ``name``, as printed."""
    from bagbot.cli.main import main

    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        code = main(["dry-run", *DRY_RUNS[name], "--json"])
    assert code == 0, f"bagbot dry-run {name} exited {code}"
    return out.getvalue()


def _golden_train() -> Iterator[str]:
    for line in (GOLDEN / "train_steps.jsonl").read_text().splitlines():
        yield _dump(_rename("train", json.loads(line)))


def _golden_dry_run(name: str) -> str:
    data = json.loads((GOLDEN / f"dry_run_{name}.json").read_text())
    return json.dumps(_rename("dry_run", data), indent=2) + "\n"


def test_training_step_log_equals_the_golden_log() -> None:
    """Every step record of the fixed-seed run equals the golden one to the byte (timings aside)."""
    got = train_log_lines()
    want = list(_golden_train())
    assert len(got) == len(want)
    for k, (a, b) in enumerate(zip(got, want, strict=True)):
        found = first_difference(json.loads(a), json.loads(b))
        assert found is None, (
            f"record {k} differs from tests/data/golden/train_steps.jsonl at {found}"
        )


@pytest.mark.parametrize("name", sorted(DRY_RUNS))
def test_dry_run_json_equals_the_golden_report(name: str) -> None:
    """The dry-run JSON report of each primitive pair equals the golden one (floats to 1e-9)."""
    found = first_difference(
        json.loads(dry_run_text(name)), json.loads(_golden_dry_run(name))
    )
    assert found is None, f"dry_run_{name}.json differs at {found}"


@pytest.mark.parametrize(
    ("got", "want", "differs"),
    [
        ({"a": 1.0 + 1e-14}, {"a": 1.0}, False),
        ({"a": 1.0 + 1e-6}, {"a": 1.0}, True),
        ({"a": 1}, {"a": 1.0}, False),
        ({"a": True}, {"a": 1.0}, True),
        ({"a": "s1"}, {"a": "s0"}, True),
        ({"a": [1, 2]}, {"a": [1, 2, 3]}, True),
        ({"b": 1, "a": 1}, {"a": 1, "b": 1}, True),
        ({"a": {"b": [0.5, "x"]}}, {"a": {"b": [0.5, "x"]}}, False),
    ],
)
def test_the_comparison_tolerates_only_float_digits(
    got: Any, want: Any, differs: bool
) -> None:
    """Floats agree to 1e-9 relative; a string, a length, a key order or a bool differs."""
    assert (first_difference(got, want) is not None) is differs


def write_goldens() -> None:
    """Record the golden files from the code as it is now."""
    GOLDEN.mkdir(parents=True, exist_ok=True)
    (GOLDEN / "train_steps.jsonl").write_text("\n".join(train_log_lines()) + "\n")
    for name in DRY_RUNS:
        (GOLDEN / f"dry_run_{name}.json").write_text(dry_run_text(name))


if __name__ == "__main__":
    if sys.argv[1:] != ["--write"]:
        sys.exit("usage: python tests/app/test_behaviour_pin.py --write")
    import os

    os.environ.setdefault("BAGBOT_DISABLE_PLUGIN_AUTOLOAD", "1")
    write_goldens()
