"""Fixtures of the robot suite: the loopback rosbridge peer, fast driver settings, small plans."""

from __future__ import annotations

import sys
from collections.abc import Callable, Iterator
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).parent))

HOME = np.array([0.0, 0.785398, 0.0, -1.5708, 0.0, 0.0, 0.0])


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
