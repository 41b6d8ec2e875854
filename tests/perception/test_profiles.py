"""Bag profiles: Table 5 built-ins, TOML profiles, registration."""

import pytest

from bagbot import registry
from perception.profiles import BAG1, BAG2, BAG3, BagProfile, load_profile
from plugins.errors import ConfigError, InvalidValueError, UnknownNameError


def test_table5_values():
    """The built-ins carry the paper's Table 5 numbers."""
    assert (
        BAG1.area_threshold_px,
        BAG1.opening_threshold_px,
        BAG1.bag_area_max_px,
        BAG1.opening_area_max_px,
    ) == (25000, 150, 34000, 3900)
    assert (
        BAG2.area_threshold_px,
        BAG2.opening_threshold_px,
        BAG2.bag_area_max_px,
        BAG2.opening_area_max_px,
    ) == (18000, 50, 28000, 3200)
    assert (BAG3.opening_length_m, BAG3.width_m, BAG3.material) == (
        0.33,
        0.26,
        "cotton",
    )
    assert BAG2.material == "polyester"


def test_registered_through_the_plugin_hook():
    """The perception plugin registers bag1..bag3 as profile values."""
    plugins = registry.load(autoload=False)
    assert {"bag1", "bag2", "bag3"} <= set(plugins.bag_profiles.names())
    assert plugins.bag_profiles.get("bag2") is BAG2
    assert {"files", "realsense"} <= set(plugins.cameras.names())


def test_load_by_name_and_toml(tmp_path):
    """load_profile takes a built-in name or a TOML file ([bag] or top level)."""
    assert load_profile("bag1") is BAG1
    path = tmp_path / "tote.toml"
    path.write_text(
        "[bag]\nname = 'tote'\narea_threshold_px = 20000\nopening_threshold_px = 100\n"
        "bag_area_max_px = 30000\nopening_area_max_px = 3000\nlabel_count = 8\n"
    )
    p = load_profile(path)
    assert (p.name, p.area_threshold_px, p.label_count) == ("tote", 20000.0, 8)
    flat = tmp_path / "flat.toml"
    flat.write_text(
        "area_threshold_px = 1\nopening_threshold_px = 1\nbag_area_max_px = 2\nopening_area_max_px = 2\n"
    )
    assert load_profile(str(flat)).name == "flat"


@pytest.mark.parametrize(
    ("text", "match"),
    [
        ("area_threshold_px = 1\n", "missing|required|opening"),
        (
            "area_threshold_px = 40000\nopening_threshold_px = 1\nbag_area_max_px = 34000\nopening_area_max_px = 2\n",
            "less than",
        ),
        (
            "area_threshold_px = 'x'\nopening_threshold_px = 1\nbag_area_max_px = 3\nopening_area_max_px = 2\n",
            "number",
        ),
        ("colour = 1\n", "unknown"),
    ],
)
def test_broken_toml(tmp_path, text, match):
    """A broken profile file is a ConfigError naming what is wrong."""
    path = tmp_path / "b.toml"
    path.write_text(text)
    with pytest.raises(ConfigError, match=match):
        load_profile(path)


def test_unknown_name_and_validation():
    """Unknown names list the built-ins; impossible thresholds are refused."""
    with pytest.raises(UnknownNameError, match="bag1"):
        load_profile("bag9")
    with pytest.raises(InvalidValueError, match="opening_threshold_px"):
        BagProfile("x", 10, 5000, 100, 3900)


def test_scaled():
    """Scaling multiplies every area and keeps the geometry."""
    p = BAG1.scaled(3.0)
    assert (p.area_threshold_px, p.opening_area_max_px, p.width_m) == (
        75000,
        11700,
        0.35,
    )
