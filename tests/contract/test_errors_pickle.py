"""A project error crosses a process boundary whole: a sweep's worker raising one does not break its pool."""

from __future__ import annotations

import pickle
from concurrent.futures import ProcessPoolExecutor

import pytest

from bagbot.physics.errors import PhysicsUnavailableError, RenderUnavailableError
from bagbot.physics.factory import physics_cell
from bagbot.physics.settings import PhysicsSettings
from learners.errors import MissingExtraError
from motion.errors import PlanRefusedError
from plugins.errors import (
    BagbotError,
    ConfigError,
    FileValueError,
    FlagUsageError,
    InvalidValueError,
    PluginError,
    StateFileError,
)

EXAMPLES = [
    InvalidValueError("zeta", 0, "an integer >= 1"),
    FileValueError(
        "c.toml [cell]", "table_z_m", float("inf"), "a finite number", "inf"
    ),
    FlagUsageError("--table", "cannot be given with --colours", True),
    ConfigError("run.toml", "not a table", key="perception"),
    StateFileError("run/steps.jsonl", "record 3 is not JSON"),
    PluginError("world x", "broken"),
    RenderUnavailableError("glx", "no display"),
    PhysicsUnavailableError(),
]


@pytest.mark.parametrize("error", EXAMPLES, ids=lambda e: type(e).__name__)
def test_an_error_pickles_with_its_message_and_attributes(error: BagbotError) -> None:
    """Pickle round trip: the same class, message and attributes."""
    back = pickle.loads(pickle.dumps(error))
    assert type(back) is type(error) and str(back) == str(error)
    assert back.__dict__ == error.__dict__


def test_every_error_class_pickles_through_the_base() -> None:
    """No error class overrides the base's pickling (each takes its own __init__ arguments)."""
    seen, todo = set(), [BagbotError]
    while todo:
        cls = todo.pop()
        seen.add(cls)
        todo.extend(c for c in cls.__subclasses__() if c not in seen)
    assert {MissingExtraError, PlanRefusedError, ConfigError} <= seen
    assert all(cls.__reduce__ is BagbotError.__reduce__ for cls in seen)


def test_a_worker_process_raising_a_config_error_hands_it_back() -> None:
    """A ConfigError raised in a process pool's worker reaches the caller as a ConfigError."""
    settings = PhysicsSettings(cell_config="/nonexistent/cell.toml")
    with ProcessPoolExecutor(1) as pool:
        future = pool.submit(physics_cell, settings)
        with pytest.raises(ConfigError) as err:
            future.result(timeout=120)
    assert err.value.key == "physics.cell_config"
