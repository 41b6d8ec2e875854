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


@pytest.mark.parametrize(
    ("flags", "named"),
    [
        (("--physics-steps", "0"), "--physics-steps: 0"),
        (("--physics-steps", "-5"), "--physics-steps: -5"),
        (("--steps-per-state", "0"), "--steps-per-state: 0"),
        (("--seed", "-1"), "--seed: -1"),
        (("--core", "-1"), "--core: -1"),
        (("--core", "4096"), "--core: 4096"),
    ],
)
def test_a_bad_flag_is_refused_in_one_line_before_anything_runs(
    flags: tuple[str, str], named: str
) -> None:
    """A count below its floor, a negative seed or a core it may not use: one line naming it, exit 2."""
    done = _run("--skip-training", *flags)
    assert done.returncode == 2 and named in done.stderr, done.stderr[-2000:]
    assert "Traceback" not in done.stderr and "steps/CPU s" not in done.stdout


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


def _children(pid: int) -> list[int]:
    """The pids whose parent is ``pid`` (Linux /proc)."""
    out = []
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        if int(fields[1]) == pid:
            out.append(int(stat.parent.name))
    return out


@pytest.mark.slow
@pytest.mark.skipif(
    not Path("/proc/self/stat").exists()
    or not hasattr(os, "sched_getaffinity")
    or len(os.sched_getaffinity(0)) < 2,
    reason="needs Linux /proc and two cores",
)
def test_the_other_half_dies_with_a_killed_benchmark() -> None:
    """Kill -9 of the benchmark mid-run: its side-by-side child exits too (no orphaned run)."""
    import signal
    import time

    proc = subprocess.Popen(
        [sys.executable, str(BENCH), "--skip-training", "--against", "defaults"],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        env={**os.environ, "BAGBOT_DISABLE_PLUGIN_AUTOLOAD": "1"},
    )
    deadline = time.monotonic() + 120
    while not (kids := _children(proc.pid)):
        assert proc.poll() is None and time.monotonic() < deadline
        time.sleep(0.05)
    time.sleep(1.0)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    deadline = time.monotonic() + 20
    while any(Path(f"/proc/{k}").exists() and "Z" not in _state(k) for k in kids):
        assert time.monotonic() < deadline, f"child {kids} outlived its parent"
        time.sleep(0.05)


def _state(pid: int) -> str:
    try:
        return Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return "Z"
