"""Which part of a cell file is the cell: the whole file, or its [cell] table (motion.cell.cell_table)."""

from __future__ import annotations

import json

import pytest

from bagbot.cell_config import load_real_config
from bagbot.cli.main import main
from motion.cell import Cell, cell_from_dict, cell_table, load_cell
from plugins.errors import ConfigError, FileValueError, InvalidValueError


def test_a_file_of_tables_without_cell_gives_the_default_cell(tmp_path) -> None:
    """[gate] alone is a cell-config file: the cell keeps its defaults, 'gate' is no cell key."""
    p = tmp_path / "g2.toml"
    p.write_text("[gate]\nstart_tolerance_rad = 0.02\n", encoding="utf-8")
    assert load_cell(p) == Cell()
    assert load_real_config(p).gate.start_tolerance_rad == 0.02


def test_a_flat_file_and_a_cell_table_mean_the_same_cell(tmp_path) -> None:
    """Cell keys at the top level or under [cell] (beside other tables) give one cell."""
    flat = tmp_path / "flat.toml"
    flat.write_text('table_margin_m = 0.04\ngripper = "2f85"\n', encoding="utf-8")
    tables = tmp_path / "tables.toml"
    tables.write_text(
        '[cell]\ntable_margin_m = 0.04\ngripper = "2f85"\n[gripper]\nport = "/dev/x"\n',
        encoding="utf-8",
    )
    assert load_cell(flat) == load_cell(tables)
    assert load_cell(flat).gripper == "2f85" and load_cell(flat).table_margin_m == 0.04
    assert load_real_config(tables).cell == load_cell(tables)
    assert load_real_config(flat, flat_ok=True).cell == load_cell(flat)


@pytest.mark.parametrize(
    ("data", "key"),
    [
        ({"table_z_m": 0.0, "gate": {"start_tolerance_rad": 0.02}}, "table_z_m"),
        ({"gat": {"start_tolerance_rad": 0.02}}, "gat"),
        ({"cell": {}, "gripper": "2f85"}, "gripper"),
    ],
)
def test_a_file_of_tables_refuses_other_keys(data, key) -> None:
    """Beside tables, a top-level key or an unknown table is refused by name."""
    with pytest.raises(ConfigError) as info:
        cell_table(data, "c.toml")
    assert info.value.key == key and "c.toml" in str(info.value)


def test_the_real_world_asks_for_tables(tmp_path) -> None:
    """load_real_config refuses a flat file (calibrate writes tables into it) unless flat_ok."""
    p = tmp_path / "flat.toml"
    p.write_text("table_z_m = 0.0\n", encoding="utf-8")
    with pytest.raises(ConfigError, match="table_z_m"):
        load_real_config(p)
    assert load_real_config(p, flat_ok=True).cell == Cell()


def test_dry_run_uses_the_gate_table_of_its_cell_file(tmp_path, capsys) -> None:
    """dry-run --cell with only [gate] plans on the default cell and gates with its tolerance."""
    p = tmp_path / "g2.toml"
    p.write_text("[gate]\nstart_tolerance_rad = 0.02\n", encoding="utf-8")
    argv = ["dry-run", "grasp", "--at", "0.5,0,0.02", "--cell", str(p), "--json"]
    assert main(argv) == 0
    report = json.loads(capsys.readouterr().out)
    assert report["cell"]["table_z_m"] == 0.0
    assert report["executed"]["gate"]["start_tolerance_rad"] == 0.02
    assert report["executed"]["gate"]["admitted"] == 1


@pytest.mark.parametrize(
    ("text", "source"),
    [
        ("[cell]\ntable_z_m = nan\n", "c.toml [cell]"),
        ("table_z_m = nan\n", "c.toml"),
    ],
    ids=["tables", "flat"],
)
def test_a_range_error_in_a_cell_file_names_the_file_and_its_part(
    tmp_path, text, source
) -> None:
    """load_cell: an InvalidValueError naming the file ([cell] only where it is a table)."""
    p = tmp_path / "c.toml"
    p.write_text(text, encoding="utf-8")
    with pytest.raises(InvalidValueError) as info:
        load_cell(p)
    err = info.value
    assert isinstance(err, FileValueError) and err.name == "table_z_m"
    assert err.source == str(tmp_path / source)
    assert str(err).startswith(f"{tmp_path / source}: table_z_m: nan is invalid:")
    with pytest.raises(ConfigError) as cfg:
        load_real_config(p, flat_ok=True)
    assert str(cfg.value).startswith(f"bad configuration in {tmp_path / source}:")
    assert cfg.value.key == "table_z_m"


def test_a_cell_built_from_a_mapping_keeps_the_plain_error() -> None:
    """cell_from_dict without a source: the Cell's own InvalidValueError, no file named."""
    with pytest.raises(InvalidValueError) as info:
        cell_from_dict({"table_margin_m": -1.0})
    assert type(info.value) is InvalidValueError and info.value.name == "table_margin_m"


@pytest.mark.parametrize(
    ("line", "key"),
    [
        ("table_z_m = 1" + "0" * 400, "table_z_m"),
        ("workspace_min_m = [1" + "0" * 400 + ", 0, 0]", "workspace_min_m"),
        ("home_q_rad = [1" + "0" * 400 + ", 0, 0, 0, 0, 0, 0]", "home_q_rad"),
    ],
)
def test_an_integer_too_large_for_a_float_is_refused_naming_the_key(
    tmp_path, line, key
) -> None:
    """A 401-digit integer in a cell file: ConfigError naming the file and key, not OverflowError."""
    p = tmp_path / "c.toml"
    p.write_text(line + "\n", encoding="utf-8")
    with pytest.raises(ConfigError, match="401 digits is too large") as info:
        load_cell(p)
    assert info.value.key == key and str(p) in str(info.value)


@pytest.mark.parametrize("key", ["joint_velocity_scale", "accel_scale"])
def test_a_scale_below_a_hundredth_is_refused_naming_the_file(tmp_path, key) -> None:
    """A 0.001 speed or acceleration scale (a 26 min, 2 GB plan): refused with its range."""
    p = tmp_path / "c.toml"
    p.write_text(f"{key} = 0.001\n", encoding="utf-8")
    with pytest.raises(InvalidValueError, match=r"\[0.01, 1\]") as info:
        load_cell(p)
    assert info.value.name == key and str(p) in str(info.value)
