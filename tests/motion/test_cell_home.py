"""The cell's waiting pose (``[cell] home_q_rad``): where every plan starts and ends, checked on load."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from bagbot.cell_config import load_real_config
from motion.cell import Cell, cell_from_dict, load_cell
from motion.model import RobotModel
from motion.planner import Planner
from motion.robot_data import load_joint_data
from plugins.errors import ConfigError, InvalidValueError

#: A tool-down pose 0.40 m above the table, every fingertip far from it.
CLEAR_HOME = (0.0, 0.1, 0.0, -1.6, 0.0, 1.4, 0.0)


def test_without_a_home_the_cell_takes_the_arms_data_home() -> None:
    """No home_q_rad: the model's home is the one in motion/data/iiwa14_limits.toml."""
    assert Cell().home_q_rad is None
    assert RobotModel.load(Cell()).home_q == pytest.approx(load_joint_data()[1])


def test_a_cell_file_sets_the_home_and_every_plan_starts_and_ends_there(
    tmp_path,
) -> None:
    """A [cell] home_q_rad is the model's home; a GRASP+LIFT plan leaves from and returns to it."""
    p = tmp_path / "cell.toml"
    p.write_text(f"[cell]\nhome_q_rad = {list(CLEAR_HOME)}\n", encoding="utf-8")
    cell = load_cell(p)
    assert cell.home_q_rad == CLEAR_HOME
    planner = Planner(cell=cell)
    assert planner.model.home_q == pytest.approx(CLEAR_HOME)
    plan = planner.plan_primitive(
        "grasp", (0.55, 0.05, 0.02), complementary="lift", height_m=0.25
    )
    assert plan.checked
    assert plan.segments[0].trajectory.q[0] == pytest.approx(CLEAR_HOME)
    assert plan.segments[-1].trajectory.q[-1] == pytest.approx(CLEAR_HOME, abs=1e-6)
    # the point of a clear home: no fingertip near the table while the arm waits
    tips = planner.model.fingertip_positions(planner.model.home_q)
    assert tips[:, 2].min() > 0.3


def test_the_home_round_trips_through_json() -> None:
    """to_dict writes the home as a list (a checkpoint's cell), and None as null."""
    d = json.loads(json.dumps(Cell(home_q_rad=CLEAR_HOME).to_dict()))
    assert d["home_q_rad"] == list(CLEAR_HOME)
    assert json.loads(json.dumps(Cell().to_dict()))["home_q_rad"] is None


@pytest.mark.parametrize(
    ("value", "says"),
    [
        ([0.0] * 6, "got 6"),
        ([0.0] * 6 + [math.nan], "7 finite joint positions"),
        ([0.0] * 6 + [True], "7 finite joint positions"),
        ("home", "7 finite joint positions"),
        ([0.0] * 6 + [7.0], "each within"),
    ],
)
def test_a_malformed_home_is_refused_by_name(value, says: str) -> None:
    """Not 7 finite numbers: InvalidValueError naming home_q_rad and what it expects."""
    with pytest.raises(InvalidValueError, match=says) as info:
        Cell(home_q_rad=value)
    assert info.value.name == "home_q_rad"


def test_a_home_inside_the_guard_band_is_refused_naming_the_joint() -> None:
    """A2 at 2.07 rad, inside its 2.094 rad limit but not its 0.05 rad guard band: refused on load, lbr_A2 named."""
    cell = Cell(home_q_rad=(0.0, 2.07, 0.0, -1.0, 0.0, 0.0, 0.0))
    with pytest.raises(InvalidValueError, match=r"lbr_A2 2\.0700 not in") as info:
        RobotModel.load(cell)
    assert info.value.name == "home_q_rad"


def test_a_home_outside_the_workspace_box_is_refused_naming_the_box() -> None:
    """A home whose TCP lies past the box's y edge (plans from it would all fail the check): refused."""
    far = (
        -0.8,
        0.4,
        -0.1,
        -1.15,
        -0.1,
        1.5,
        -0.1,
    )  # TCP y = -0.48 m, the box ends at -0.45
    with pytest.raises(InvalidValueError, match="workspace box") as info:
        RobotModel.load(Cell(home_q_rad=far))
    assert info.value.name == "home_q_rad" and "-0.45" in str(info.value)


def test_a_home_near_the_table_is_refused_naming_the_spheres() -> None:
    """A home that puts the hand under the table margin would start every plan unsafe: refused."""
    low = (0.0, 0.82, 0.0, -1.5708, 0.0, 0.785398, 0.0)  # tool down, TCP 2.6 cm up
    model = RobotModel.load(Cell())
    assert model.clearances(np.asarray(low)).min() < 0.0
    with pytest.raises(InvalidValueError, match=r"table_margin_m=0\.03") as info:
        RobotModel.load(Cell(home_q_rad=low))
    assert info.value.name == "home_q_rad"
    assert "finger" in str(info.value) or "tip" in str(info.value)


def test_a_malformed_joint_is_named(tmp_path) -> None:
    """NaN at A3: the message says which joint; numpy numbers are numbers."""
    with pytest.raises(InvalidValueError, match="A3 is nan"):
        Cell(home_q_rad=(0.0, 0.1, math.nan, -1.6, 0.0, 1.4, 0.0))
    assert Cell(home_q_rad=np.asarray(CLEAR_HOME, dtype=np.float32)).home_q_rad == (
        pytest.approx(CLEAR_HOME, abs=1e-6)
    )


def test_the_cell_reads_back_what_it_writes() -> None:
    """cell_from_dict(cell.to_dict()) is the cell, with the home unset or set."""
    for cell in (Cell(), Cell(home_q_rad=CLEAR_HOME)):
        assert cell_from_dict(cell.to_dict()) == cell


def test_a_cell_config_with_an_unsafe_home_is_refused_naming_the_file(tmp_path) -> None:
    """A home near the table in a cell config: ConfigError naming the file and home_q_rad, when read."""
    p = tmp_path / "cell.toml"
    low = [0.0, 0.82, 0.0, -1.5708, 0.0, 0.785398, 0.0]
    p.write_text(f"[cell]\nhome_q_rad = {low}\n", encoding="utf-8")
    with pytest.raises(ConfigError, match="table_margin_m") as info:
        load_real_config(
            p
        )  # the real world's, the physics world's and calibrate's reader
    assert info.value.key == "home_q_rad" and "cell.toml [cell]" in str(info.value)
    with pytest.raises(InvalidValueError, match="table_margin_m"):
        RobotModel.load(load_cell(p))  # a flat reader (dry-run): refused at the model


def test_a_cell_file_with_a_short_home_names_the_file_and_key(tmp_path) -> None:
    """[cell] home_q_rad = [1, 2]: ConfigError naming the key and the file."""
    p = tmp_path / "cell.toml"
    p.write_text("[cell]\nhome_q_rad = [1, 2]\n", encoding="utf-8")
    with pytest.raises(ConfigError, match="7 joint positions") as info:
        load_cell(p)
    assert info.value.key == "home_q_rad" and "cell.toml" in str(info.value)
