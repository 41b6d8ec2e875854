"""The shared checks of plugins/checks.py and plugins/files.py: one number rule for every wing."""

from __future__ import annotations

import pytest

from plugins.checks import check_number, expect_float, number_problem, shown
from plugins.errors import ConfigError, InvalidValueError
from plugins.files import fsync_dir


def test_number_problem_states_each_kind_of_bound() -> None:
    """Two bounds, one bound or none: the expectation names what is accepted."""
    assert number_problem(0.5, 0.0, 1.0) is None
    assert number_problem(2.0, 0.0, 1.0) == "a finite number in [0, 1]"
    assert number_problem(0.0, 0.0, None, low_open=True) == "a finite number > 0"
    assert number_problem(-1.0, 0.0, None) == "a finite number >= 0"
    assert number_problem(3.0, None, 2.0) == "a finite number <= 2"
    assert number_problem(float("nan"), None, None) == "a finite number"
    assert number_problem(True, None, None) == "a finite number"


def test_expect_float_is_the_learners_hyperparameter_check() -> None:
    """expect_float returns a float and raises InvalidValueError naming the value."""
    assert expect_float("epsilon", 1, 0.0, 1.0) == 1.0
    assert isinstance(expect_float("epsilon", 1, 0.0, 1.0), float)
    with pytest.raises(InvalidValueError) as info:
        expect_float("alpha", 0.0, 0.0, 1.0, low_open=True)
    assert info.value.name == "alpha" and info.value.value == 0.0
    assert "(0, 1]" in info.value.expected


def test_check_number_raises_config_error_naming_the_key() -> None:
    """check_number (settings files) raises ConfigError with the key."""
    with pytest.raises(ConfigError) as info:
        check_number("run.toml", "train.seed", -1, 0, 10, True)
    assert info.value.key == "train.seed"


def test_an_integer_bound_is_exact_and_printed_in_full() -> None:
    """2**63 - 1 is inside [0, 2**63 - 1] and 2**63 is not; the bound reads 9223372036854775807."""
    top = 2**63 - 1
    assert number_problem(top, 0, top, integer=True) is None
    assert number_problem(top + 1, 0, top, integer=True) == (
        "an integer in [0, 9223372036854775807]"
    )
    assert number_problem(10**400, 0, top, integer=True) == (
        "an integer in [0, 9223372036854775807]"
    )  # a 400-digit TOML integer: no OverflowError
    assert number_problem(10**400, 0, top, integer=True) == (
        "an integer in [0, 9223372036854775807]"
    )  # a 400-digit TOML integer: no OverflowError
    assert number_problem(0.5, 0.0, 1.0) is None
    assert number_problem(2.0, 0.0, 1.5) == "a finite number in [0, 1.5]"


@pytest.mark.parametrize(
    ("value", "text"),
    [
        (True, "true"),
        ("x", '"x"'),
        ((9,), "[9]"),
        ([1, 2.5], "[1, 2.5]"),
        (float("nan"), "nan"),
        (float("-inf"), "-inf"),
        (3, "3"),
        ("é", '"é"'),
        ({"a": 1, "b": [True]}, "{a = 1, b = [true]}"),
    ],
)
def test_a_value_is_shown_as_toml_writes_it(value: object, text: str) -> None:
    """Messages show what the file holds (true, [9]), not Python's repr (True, (9,))."""
    assert shown(value) == text


def test_check_number_shows_the_value_as_written() -> None:
    """A bool where an integer goes reads 'true is not an integer'."""
    with pytest.raises(ConfigError, match="true is not an integer in"):
        check_number("run.toml", "physics.solver_iterations", True, 1, 1000, True)


def test_fsync_dir_syncs_a_folder_and_passes_over_a_missing_one(tmp_path) -> None:
    """A real folder is synced; a folder that does not exist is passed over, not raised."""
    fsync_dir(tmp_path)
    fsync_dir(tmp_path / "missing")


def test_renamed_keys_read_the_old_driver_key_and_refuse_both(caplog) -> None:
    """[driver] speed_scale is read as playback_speed_scale (logged); both keys at once are refused."""
    from motion.drivers.lbr_settings import settings_from_dict

    with caplog.at_level("WARNING", logger="plugins.checks"):
        settings = settings_from_dict({"speed_scale": 0.5}, source="cell.toml [driver]")
    assert settings.playback_speed_scale == 0.5
    assert "'speed_scale' is deprecated, read as 'playback_speed_scale'" in caplog.text
    with pytest.raises(ConfigError) as info:
        settings_from_dict({"speed_scale": 0.5, "playback_speed_scale": 0.5})
    assert info.value.key == "speed_scale"


def test_read_text_refuses_a_fifo_and_a_device_without_reading(tmp_path):
    """A FIFO (which would block) and /dev/zero (endless) are ConfigErrors naming the path."""
    import os

    from plugins.checks import read_text
    from plugins.errors import ConfigError

    fifo = tmp_path / "config.toml"
    os.mkfifo(fifo)
    for path in (fifo, "/dev/zero"):
        with pytest.raises(ConfigError, match="not a regular file") as info:
            read_text(path, "run config (TOML)")
        assert str(path) in str(info.value)


def test_read_text_refuses_a_document_larger_than_the_cap(tmp_path, monkeypatch):
    """A file over MAX_DOCUMENT_BYTES is refused by its size, not read into memory."""
    import plugins.checks
    from plugins.checks import read_text
    from plugins.errors import ConfigError

    monkeypatch.setattr(plugins.checks, "MAX_DOCUMENT_BYTES", 10)
    big = tmp_path / "big.toml"
    big.write_text("x = 1\n" * 5)
    with pytest.raises(ConfigError, match="30 bytes is too large"):
        read_text(big)


def test_json_loads_refuses_a_key_given_twice():
    """{"a": 1, "a": 2} is a ValueError naming the key, where json.loads keeps the last."""
    from plugins.checks import json_loads

    assert json_loads('{"a": {"b": 1}, "c": [1, 2]}') == {"a": {"b": 1}, "c": [1, 2]}
    for text in ('{"a": 1, "a": 2}', '{"x": {"fx": 615, "fx": 1}}'):
        with pytest.raises(ValueError, match="given twice"):
            json_loads(text)
