"""A view server run as a real ``bagbot`` process: a free loopback port, start it, wait for its URL."""

from __future__ import annotations

import socket
import subprocess
import sys
import time
from pathlib import Path


def free_port() -> int:
    """A port on 127.0.0.1 that nothing listens on now."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def serve(argv: list[str], cwd: Path) -> tuple[subprocess.Popen, str, list[str]]:
    """Start ``bagbot ARGV`` and wait for the page's URL line: (process, URL, lines so far)."""
    proc = subprocess.Popen(
        [sys.executable, "-m", "bagbot.cli.main", *argv],
        cwd=cwd,
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
    )
    deadline = time.monotonic() + 240.0
    seen: list[str] = []
    while time.monotonic() < deadline:
        line = proc.stdout.readline()
        if not line:
            break
        seen.append(line)
        if line.startswith("view: http://127.0.0.1:"):
            return proc, line.split()[1], seen
    proc.kill()
    proc.wait()
    raise AssertionError("no URL printed: " + "".join(seen[-20:]))
