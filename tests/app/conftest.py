"""Fixtures of the application tests: quick run configs on the sim world."""

import pytest

from bagbot.config import RunConfig


@pytest.fixture
def quick_config() -> RunConfig:
    """Ground-truth observer, primitives' targets executed: milliseconds per step."""
    return RunConfig().replace(
        sim={"observer": "oracle", "planning": "skip"},
        train={"steps_per_state": 4, "seed": 7},
        eval={"attempts": 3},
    )
