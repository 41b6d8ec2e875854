"""Ctrl-C and resume as the operator sees them: the resume command, no temporary file, one line."""

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from bagbot import resume, training
from bagbot.checkpoint import CHECKPOINT_NAME, write_atomic
from bagbot.interrupts import deferred_interrupt
from bagbot.runlog import LOG_NAME, read_log
from plugins.errors import StateFileError

sys.path.insert(0, str(Path(__file__).parent))
from kill_helpers import (
    assert_same_run,
    env,
    quick_args,
    quick_config,
    reference,
    run_train,
    train_cmd,
)


def test_ctrl_c_is_held_until_the_commit_ends():
    """A SIGINT inside the commit block raises KeyboardInterrupt only when the block ends."""
    reached_end = False
    with pytest.raises(KeyboardInterrupt), deferred_interrupt():
        os.kill(os.getpid(), signal.SIGINT)
        time.sleep(0.01)
        reached_end = True
    assert reached_end
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler


def test_interrupted_atomic_write_leaves_no_temporary_file(tmp_path, monkeypatch):
    """Ctrl-C in the middle of an atomic write: the old file stays, no .tmp is left."""
    target = tmp_path / "checkpoint.json"
    target.write_text("old")

    def interrupted(fd):
        raise KeyboardInterrupt

    monkeypatch.setattr(os, "fsync", interrupted)
    with pytest.raises(KeyboardInterrupt):
        write_atomic(target, "new" * 1000)
    assert target.read_text() == "old"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["checkpoint.json"]


@pytest.mark.parametrize(
    ("signum", "code", "word"),
    [(signal.SIGINT, 130, "interrupted"), (signal.SIGTERM, 143, "terminated")],
)
def test_ctrl_c_prints_the_resume_command_and_the_resume_says_where(
    tmp_path, signum, code, word
):
    """SIGINT (130) or a scheduler's SIGTERM (143): the resume command, no .tmp, no unsaved record."""
    steps, seed = 30, 6
    run_dir = tmp_path / "run"
    proc = subprocess.Popen(
        train_cmd(*quick_args(steps, seed), "--run-dir", str(run_dir)),
        env=env(),
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
    )
    deadline = time.monotonic() + 120
    while proc.poll() is None and time.monotonic() < deadline:
        if len(read_log(run_dir / LOG_NAME).records) >= 3:
            break
        time.sleep(0.005)
    proc.send_signal(signum)
    err = proc.communicate(timeout=120)[1]
    assert proc.returncode == code, err
    assert err.strip().splitlines()[-1] == (
        f"bagbot: {word}; continue with: bagbot train --resume {run_dir}"
    )
    assert not [p.name for p in run_dir.iterdir() if p.name.endswith(".tmp")]
    checkpoint = json.loads((run_dir / CHECKPOINT_NAME).read_text())
    assert len(read_log(run_dir / LOG_NAME).records) == checkpoint["log_records"]
    done = run_train("--resume", str(run_dir))
    assert done.returncode == 0, done.stderr
    step = checkpoint["position"]["steps"]
    record = checkpoint["log_records"]
    assert done.stderr.strip().splitlines() == [
        f"bagbot: resuming {run_dir} at step {step} of {4 * steps} (record {record})"
    ]
    assert_same_run(run_dir, reference(tmp_path, quick_config(steps, seed)), 4 * steps)


def test_resume_after_an_unsaved_record_says_so_once(tmp_path, quick_config):
    """One record after the last checkpoint: resume prints one line naming the step and the drop."""
    run_dir = tmp_path / "run"
    training.train(quick_config, run_dir, max_records=6)
    whole = reference(tmp_path, quick_config)
    lines = (whole / LOG_NAME).read_bytes().splitlines(keepends=True)
    with open(run_dir / LOG_NAME, "ab") as fh:
        fh.write(
            lines[6] + lines[7][:40]
        )  # a kill after a whole record and half the next
    with pytest.raises(StateFileError, match="at most one unsaved record"):
        resume.resume(run_dir)
    offset = json.loads((run_dir / CHECKPOINT_NAME).read_text())["log_offset"]
    with open(run_dir / LOG_NAME, "r+b") as fh:
        fh.truncate(offset + len(lines[6]))  # the whole unsaved record stays
    done = run_train("--resume", str(run_dir))
    assert done.returncode == 0, done.stderr
    assert done.stderr.strip().splitlines() == [
        f"bagbot: resuming {run_dir} at step 6 of 16 (record 6); "
        "dropped 1 record written after the last checkpoint (re-run now)"
    ]
    assert_same_run(run_dir, whole, 16)


def test_sigterm_is_held_until_the_commit_ends():
    """A SIGTERM inside the commit block reaches the CLI's handler only when the block ends."""
    from bagbot.cli.interrupts import Terminated, sigterm_as_interrupt

    reached_end = False
    with pytest.raises(Terminated), sigterm_as_interrupt(), deferred_interrupt():
        os.kill(os.getpid(), signal.SIGTERM)
        time.sleep(0.01)
        reached_end = True
    assert reached_end
    assert signal.getsignal(signal.SIGTERM) is signal.SIG_DFL


@pytest.mark.parametrize("terminated", [False, True])
def test_a_stop_while_the_commands_load_is_one_line(monkeypatch, capsys, terminated):
    """Ctrl-C or SIGTERM while the command modules are imported: one line, 130 or 143, no traceback."""
    from bagbot.cli import main as cli
    from bagbot.cli.interrupts import Terminated

    def stopped():
        raise Terminated() if terminated else KeyboardInterrupt()

    monkeypatch.setattr(cli, "build_parser", stopped)
    assert cli.main(["learners"]) == (143 if terminated else 130)
    word = "terminated" if terminated else "interrupted"
    assert capsys.readouterr().err == f"bagbot: {word}\n"


def test_a_sweeps_workers_die_on_sigterm_as_by_default():
    """Under the CLI's SIGTERM handler, the --jobs workers still have the default one (a kill ends them)."""
    from bagbot.cli.interrupts import sigterm_as_interrupt
    from bagbot.sweep import LocalExecutor

    with sigterm_as_interrupt():
        handlers = LocalExecutor(jobs=2).map(signal.getsignal, [signal.SIGTERM] * 2)
    assert handlers == [signal.SIG_DFL] * 2
