"""A document nested too deeply for Python's parsers is refused like any broken file.

``[[[...]]]`` 100 000 levels deep made ``json.loads`` and ``tomllib.loads``
raise RecursionError, which no reader's ``except ValueError`` caught: a
traceback instead of one line naming the file.
"""

from __future__ import annotations

from pathlib import Path

import pytest

from bagbot.checkpoint import load_checkpoint
from bagbot.run_dir import load_run_config
from bagbot.runlog import read_log
from learners.persistence import load_learner
from plugins.checks import json_loads, read_document, toml_loads
from plugins.errors import BagbotError, ConfigError, StateFileError

DEPTH = 100_000
DEEP_JSON = "[" * DEPTH + "]" * DEPTH
DEEP_TOML = "a = " + DEEP_JSON


def test_the_parsers_name_deep_nesting_as_a_value_error() -> None:
    """json_loads and toml_loads: ValueError 'nested too deeply', never RecursionError."""
    with pytest.raises(ValueError, match="nested too deeply"):
        json_loads(DEEP_JSON)
    with pytest.raises(ValueError, match="nested too deeply"):
        toml_loads(DEEP_TOML)
    assert json_loads("[[1]]") == [[1]] and toml_loads("a = [[1]]") == {"a": [[1]]}


@pytest.mark.parametrize(
    ("name", "text"), [("c.toml", DEEP_TOML), ("c.json", DEEP_JSON)]
)
def test_a_deep_config_file_is_a_config_error_naming_it(
    tmp_path: Path, name: str, text: str
) -> None:
    """read_document (every config reader): ConfigError naming the file."""
    p = tmp_path / name
    p.write_text(text, encoding="utf-8")
    with pytest.raises(ConfigError, match="nested too deeply") as err:
        read_document(p, "run configuration")
    assert str(p) in str(err.value)


@pytest.mark.parametrize(
    ("name", "read"),
    [
        ("checkpoint.json", lambda d: load_checkpoint(d)),
        ("learner.json", lambda d: load_learner(d / "learner.json", {})),
        ("steps.jsonl", lambda d: read_log(d / "steps.jsonl")),
        ("meta.json", lambda d: load_run_config(d)),
    ],
)
def test_a_deep_run_file_is_a_state_file_error_naming_it(
    tmp_path: Path, name: str, read
) -> None:
    """The checkpoint, the learner file, a log line and meta.json: StateFileError naming the file."""
    (tmp_path / name).write_text(DEEP_JSON + "\n", encoding="utf-8")
    with pytest.raises(BagbotError) as err:
        read(tmp_path)
    assert isinstance(err.value, StateFileError)
    assert name in str(err.value)
