"""Fixtures of the robot suite: the loopback rosbridge peer, fast driver settings, small plans."""

from __future__ import annotations

import sys
from collections.abc import Callable, Iterator
from pathlib import Path

import pytest

from motion.robot_data import load_joint_data

sys.path.insert(0, str(Path(__file__).parent))

#: The arm's default home (the peers start there, as a real arm waits at it).
HOME = load_joint_data()[1]


@pytest.fixture
def rosbridge() -> Iterator[Callable[..., object]]:
    """Start test rosbridge servers on 127.0.0.1; all are stopped at the end."""
    pytest.importorskip("websockets")
    from rosbridge_server import RosbridgeTestServer

    started: list[RosbridgeTestServer] = []

    def start(**kwargs: object) -> RosbridgeTestServer:
        kwargs.setdefault("q0", HOME)
        server = RosbridgeTestServer(**kwargs).start()  # type: ignore[arg-type]
        started.append(server)
        return server

    yield start
    for server in started:
        server.stop()
