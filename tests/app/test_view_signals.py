"""How a view server ends: Ctrl+C (the documented way) exits with the command's code, SIGTERM with 143."""

from __future__ import annotations

import signal
import sys
from pathlib import Path

import pytest

pytest.importorskip("viser", reason="the [view] extra (viser) is not installed")

sys.path.insert(0, str(Path(__file__).parent))
from view_process import free_port, serve


@pytest.mark.parametrize(
    ("sig", "code", "last"),
    [(signal.SIGINT, 0, "view: stopped"), (signal.SIGTERM, 143, "bagbot: terminated")],
    ids=["ctrl-c", "sigterm"],
)
def test_a_view_ends_with_the_exit_code_of_what_stopped_it(
    sig: int, code: int, last: str, tmp_path: Path
) -> None:
    """The server stops and says so; SIGINT exits 0 (the plan was feasible), SIGTERM 143."""
    argv = [
        "dry-run",
        "grasp",
        "--at",
        "0.55,0,0.02",
        "--view",
        "--port",
        str(free_port()),
    ]
    proc, _, seen = serve(argv, tmp_path)
    try:
        proc.send_signal(sig)
        rest, _ = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    out = "".join(seen) + rest
    assert proc.returncode == code, out[-2000:]
    assert "view: stopped" in out and out.strip().splitlines()[-1] == last
    assert "Traceback" not in out


def test_dry_run_view_with_json_keeps_stdout_one_document(tmp_path: Path) -> None:
    """--view --json: the URL, viser's banner and its stop line go to stderr; stdout parses as JSON."""
    import json
    import subprocess
    import time

    argv = ["dry-run", "grasp", "--at", "0.55,0,0.02", "--json", "--view"]
    proc = subprocess.Popen(
        [sys.executable, "-m", "bagbot.cli.main", *argv, "--port", str(free_port())],
        cwd=tmp_path,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    seen = []
    try:
        deadline = time.monotonic() + 240.0
        while time.monotonic() < deadline:
            line = proc.stderr.readline()
            if not line or line.startswith("view: http://127.0.0.1:"):
                break
            seen.append(line)
        proc.send_signal(signal.SIGINT)
        out, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert proc.returncode == 0, "".join(seen) + err
    assert json.loads(out)["feasible"] is True
    assert "view: stopped" in err
