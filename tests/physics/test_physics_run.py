"""A training run on the MuJoCo world end to end: killed, resumed, the same as unbroken, then evaluated.

Issue 14, item 6, and DESIGN.md invariant 4 on the physics world: `bagbot
train --world mujoco` SIGKILLed while its first step makes a fold level, resumed,
SIGKILLed after its second record and resumed again holds the same records and
learner as the run left alone (each step starts from the
set-up of its state, so the physics state needs no checkpoint), and `bagbot
evaluate` reads the run and prints its table, on its own bag and on Bag 2.
One step per state: about 300 s of CPU in all (the two runs and two
one-attempt evaluations).
"""

from __future__ import annotations

import json
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

pytest.importorskip("mujoco", reason="the [physics] extra (mujoco) is not installed")

sys.path.insert(0, str(Path(__file__).parent))
sys.path.insert(0, str(Path(__file__).parents[1] / "app"))
from gl_check import require_offscreen_gl
from kill_helpers import assert_same_run, env, reference, train_cmd

from bagbot.cli.main import main
from bagbot.config import RunConfig
from bagbot.runlog import LOG_NAME

ARGS = ["--world", "mujoco", "--steps-per-state", "1", "--seed", "3"]


def _log_lines(run_dir: Path) -> int:
    try:
        return (run_dir / LOG_NAME).read_bytes().count(b"\n")
    except FileNotFoundError:
        return 0


@pytest.mark.slow
def test_a_killed_mujoco_run_resumes_to_the_unbroken_one_and_evaluates(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """SIGKILL while a fold level is made, then after the second record, `--resume`: the unbroken run's records; evaluate prints the table."""
    require_offscreen_gl()
    killed = tmp_path / "killed"
    # first killed while the first step makes its fold level (kept in memory
    # only): nothing of it is on record, and the resumed run makes it again
    making = tmp_path / "making.err"
    with making.open("wb") as sink:
        proc = subprocess.Popen(
            [*train_cmd(*ARGS, "-v"), "--run-dir", str(killed)],
            env=env(),
            stdout=subprocess.DEVNULL,
            stderr=sink,
        )
    try:
        deadline = time.monotonic() + 600
        while b"making step 1's folded bag" not in making.read_bytes():
            assert proc.poll() is None, making.read_text()[-2000:]
            assert time.monotonic() < deadline, "no fold level made in 600 s"
            time.sleep(0.05)
        time.sleep(2.0)  # inside the making (it takes 20-60 s of CPU)
        assert b"made step 1's folded bag" not in making.read_bytes()
    finally:  # killed whatever happened: no orphan holds the run directory
        proc.send_signal(signal.SIGKILL)
        proc.wait()
    assert _log_lines(killed) == 0
    # then killed after its second record
    err = tmp_path / "first.err"  # a file, not a pipe nobody reads while we poll
    with err.open("wb") as sink:
        proc = subprocess.Popen(
            train_cmd("--resume", str(killed)),
            env=env(),
            stdout=subprocess.DEVNULL,
            stderr=sink,
        )
    deadline = time.monotonic() + 600
    while _log_lines(killed) < 2 and proc.poll() is None:
        assert time.monotonic() < deadline, "no second record in 600 s"
        time.sleep(0.05)
    assert proc.poll() is None, err.read_text()[-2000:]
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    resumed = subprocess.run(
        train_cmd("--resume", str(killed)),
        env=env(),
        capture_output=True,
        text=True,
        timeout=900,
    )
    assert resumed.returncode == 0, resumed.stderr[-2000:]

    config = RunConfig().replace(
        world="mujoco", train={"steps_per_state": 1, "seed": 3}
    )
    assert_same_run(killed, reference(tmp_path, config), counted_steps=4)

    capsys.readouterr()
    assert main(["evaluate", str(killed), "--attempts", "1"]) == 0
    out = capsys.readouterr().out
    for row in ("step 1", "step 4", "from step 1"):
        assert row in out, out
    # on another bag: the world sizes its cloth to Bag 2's profile
    assert main(["evaluate", str(killed), "--attempts", "1", "--bag", "bag2"]) == 0
    assert "on mujoco (bag2)" in capsys.readouterr().out
    # a run trained on another cell (its checkpoint's world says so): refused
    checkpoint = killed / "checkpoint.json"
    document = json.loads(checkpoint.read_text())
    document["world"]["cell"]["gripper"] = "2f85"
    checkpoint.write_text(json.dumps(document))
    assert main(["evaluate", str(killed), "--attempts", "1"]) == 2
    err_line = capsys.readouterr().err
    assert "physics.cell_config" in err_line and "gripper '2f85'" in err_line
