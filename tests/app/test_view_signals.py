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
