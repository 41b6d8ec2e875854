"""benchmarks/physics.py --against: the two configs at once, one core each, one side-by-side table."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

pytest.importorskip("mujoco", reason="the [physics] extra (mujoco) is not installed")

sys.path.insert(0, str(Path(__file__).parent))
from gl_check import require_offscreen_gl

BENCH = Path(__file__).resolve().parents[2] / "benchmarks" / "physics.py"


def _run(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, str(BENCH), *args],
        capture_output=True,
        text=True,
        timeout=900,
        env={**os.environ, "BAGBOT_DISABLE_PLUGIN_AUTOLOAD": "1"},
    )


def test_a_missing_against_config_is_refused_before_anything_runs(tmp_path) -> None:
    """--against a file that is not there: one line naming it, exit 2, nothing measured."""
    missing = tmp_path / "nope.toml"
    done = _run("--skip-training", "--against", str(missing))
    assert done.returncode == 2
    assert str(missing) in done.stderr and "steps/CPU s" not in done.stdout


@pytest.mark.slow
@pytest.mark.skipif(
    not hasattr(os, "sched_getaffinity") or len(os.sched_getaffinity(0)) < 2,
    reason="the side-by-side run needs two cores",
)
def test_against_prints_both_runs_and_their_rates_side_by_side(tmp_path) -> None:
    """--against another [physics] (a finer step): both reports, then one row per state with two rates."""
    require_offscreen_gl()
    other = tmp_path / "other.toml"
    other.write_text("[physics]\ntimestep_s = 0.001\n", encoding="utf-8")
    done = _run("--skip-training", "--physics-steps", "20", "--against", str(other))
    assert done.returncode == 0, done.stderr[-2000:]
    out = done.stdout
    assert "== defaults" in out and f"== {other}" in out
    assert "[physics] unlike the defaults: {'timestep_s': 0.001}" in out
    side = out[out.index("== side by side") :].splitlines()
    rows = [
        line
        for line in side
        if line.startswith(("bag asleep", "flat bag", "folded", "gripper"))
    ]
    assert len(rows) == 4
    for line in rows:
        a, b = (float(v) for v in line.split()[-2:])
        assert a > 0 and b > 0
