"""How a view server ends: Ctrl+C (the documented way) exits with the command's code, SIGTERM with 143."""

from __future__ import annotations

import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest

pytest.importorskip("viser", reason="the [view] extra (viser) is not installed")


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _serve_and_signal(sig: int, cwd: Path) -> tuple[int, str]:
    """``bagbot dry-run grasp --view`` until its URL line, then ``sig``: (exit code, output)."""
    argv = ["dry-run", "grasp", "--at", "0.55,0,0.02", "--view", "--port"]
    proc = subprocess.Popen(
        [sys.executable, "-m", "bagbot.cli.main", *argv, str(_free_port())],
        cwd=cwd,
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
    )
    seen = []
    deadline = time.monotonic() + 240.0
    try:
        while time.monotonic() < deadline:
            line = proc.stdout.readline()
            if not line:
                break
            seen.append(line)
            if line.startswith("view: http://127.0.0.1:"):
                proc.send_signal(sig)
                rest, _ = proc.communicate(timeout=60)
                return proc.returncode, "".join(seen) + rest
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    raise AssertionError("no URL printed: " + "".join(seen[-20:]))


@pytest.mark.parametrize(
    ("sig", "code", "last"),
    [(signal.SIGINT, 0, "view: stopped"), (signal.SIGTERM, 143, "bagbot: terminated")],
    ids=["ctrl-c", "sigterm"],
)
def test_a_view_ends_with_the_exit_code_of_what_stopped_it(
    sig: int, code: int, last: str, tmp_path: Path
) -> None:
    """The server stops and says so; SIGINT exits 0 (the plan was feasible), SIGTERM 143."""
    got, out = _serve_and_signal(sig, tmp_path)
    assert got == code, out[-2000:]
    assert "view: stopped" in out and out.strip().splitlines()[-1] == last
    assert "Traceback" not in out
