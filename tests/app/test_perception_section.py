"""The run config's [perception]: training and evaluation perceive with it, bad values are named."""

from __future__ import annotations

import json
import math
import sys
import tomllib
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).parent))

from cell_world import CellWorld

from bagbot.cli.main import main
from bagbot.config import RunConfig
from bagbot.pipeline import Loop
from bagbot.sim.world import SimWorld
from perception.settings import PerceptionSettings
from plugins.errors import ConfigError
from plugins.states import TaskState

TABLE = {
    "carry_height_m": 0.55,
    "zeta": 4,
    "segmentation": {"bag_hsv_lower": [0, 0, 110], "roi_px": [10, 20, 600, 440]},
}


def test_the_runs_perception_table_reaches_the_perceiver_on_the_worlds_table() -> None:
    """[perception] values are the perceiver's; the table plane stays the world's."""
    config = RunConfig.from_mapping({"perception": TABLE}, "run.toml")
    settings = Loop(config, CellWorld(0.04)).perceiver.settings
    assert settings.carry_height_m == 0.55
    assert settings.zeta == 4
    assert settings.segmentation.bag_hsv_lower == (0, 0, 110)
    assert settings.segmentation.roi_px == (10, 20, 600, 440)
    assert settings.table_z_m == 0.04


def test_a_run_directory_from_before_perception_resumes_on_the_defaults(
    tmp_path: Path,
) -> None:
    """A config.toml written without [perception] reads back with the perceiver's defaults."""
    text = RunConfig().to_toml()
    old = text.split("[perception]")[0]
    path = tmp_path / "config.toml"
    path.write_text(old)
    assert RunConfig.load(path).perception == PerceptionSettings()
    assert RunConfig.load(path).to_dict() == RunConfig().to_dict()


def test_the_perception_table_round_trips_through_config_toml() -> None:
    """config.toml of a run directory holds [perception] and reads back equal."""
    config = RunConfig.from_mapping({"perception": TABLE}, "run.toml")
    text = config.to_toml()
    parsed = tomllib.loads(text)
    assert parsed["perception"]["segmentation"]["roi_px"] == [10, 20, 600, 440]
    assert "table_z_m" not in parsed["perception"]
    assert RunConfig.from_mapping(parsed, "again") == config
    assert RunConfig.from_mapping(RunConfig().to_dict()) == RunConfig()


def test_an_unset_roi_is_left_out_of_the_table_and_comes_back_unset() -> None:
    """TOML has no null: roi_px None is left out, and reading back gives None again."""
    table = PerceptionSettings().to_dict()
    assert "roi_px" not in table["segmentation"]
    assert PerceptionSettings.from_dict(table).segmentation.roi_px is None


def test_replace_changes_one_segmentation_key_and_keeps_the_others() -> None:
    """RunConfig.replace merges [perception.segmentation] key by key."""
    config = RunConfig.from_mapping({"perception": TABLE}, "run.toml")
    changed = config.replace(perception={"segmentation": {"close_kernel_px": 7}})
    seg = changed.perception.segmentation
    assert seg.close_kernel_px == 7
    assert seg.roi_px == (10, 20, 600, 440)
    assert seg.bag_hsv_lower == (0, 0, 110)


def test_a_table_plane_in_a_built_config_is_refused() -> None:
    """RunConfig(perception=...(table_z_m=...)) is refused: config.toml would not keep it."""
    with pytest.raises(ConfigError) as err:
        RunConfig(perception=PerceptionSettings(table_z_m=0.2))
    assert err.value.key == "perception.table_z_m"


def test_the_oracle_observer_says_it_does_not_use_the_perception_table(
    caplog: pytest.LogCaptureFixture,
) -> None:
    """Observer = "oracle" with a [perception] table: one warning that it is not used."""
    config = RunConfig.from_mapping(
        {"perception": {"zeta": 4}, "sim": {"observer": "oracle"}}
    )
    with caplog.at_level("WARNING", logger="bagbot.pipeline"):
        Loop(config, SimWorld(seed=0))
    assert any("[perception] table is not used" in r.message for r in caplog.records)
    caplog.clear()
    with caplog.at_level("WARNING", logger="bagbot.pipeline"):
        Loop(RunConfig.from_mapping({"sim": {"observer": "oracle"}}), SimWorld(seed=0))
    assert not caplog.records


def test_a_training_run_perceives_with_its_perception_table(tmp_path: Path) -> None:
    """`bagbot train --config` with [perception] zeta = 4: s0 offers 16 grasp points, recorded."""
    path = tmp_path / "run.toml"
    path.write_text('[perception]\nzeta = 4\n[sim]\nobserver = "perception"\n')
    run = tmp_path / "run"
    args = ["train", "--config", str(path), "--run-dir", str(run)]
    code = main([*args, "--steps-per-state", "1", "--planning", "skip", "--seed", "1"])
    assert code == 0
    first = json.loads((run / "steps.jsonl").read_text().splitlines()[0])
    assert first["observation"]["state"] == "s0"
    assert first["observation"]["n_primary"] == 16
    recorded = RunConfig.load(run / "config.toml")
    assert recorded.perception.zeta == 4


@pytest.mark.parametrize(
    ("toml", "key", "expected"),
    [
        ("[perception]\ncarry_height_m = nan\n", "perception.carry_height_m", "finite"),
        ("[perception]\ntable_z_m = 0.1\n", "perception.table_z_m", "the world's"),
        ("[perception]\nzeta = 0\n", "perception.zeta", "[1, 100]"),
        ("[perception]\nzeta = 30000\n", "perception.zeta", "[1, 100]"),
        ("[perception]\nzeta_x = 3\n", "perception.zeta_x", "accepted: area_units"),
        ("[perception]\nsegmentation = 3\n", "perception.segmentation", "a table"),
        (
            "[perception.segmentation]\nopen_kernel_px = -1\n",
            "perception.segmentation.open_kernel_px",
            ">= 0",
        ),
        (
            '[perception]\nopening_method = "guess"\n',
            "perception.opening_method",
            "polygon",
        ),
    ],
)
def test_a_bad_perception_value_is_named_in_one_line(
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
    toml: str,
    key: str,
    expected: str,
) -> None:
    """A bad [perception] value: one line naming perception.<key>, exit code 2, no run directory."""
    path = tmp_path / "run.toml"
    path.write_text(toml)
    with pytest.raises(ConfigError) as err:
        RunConfig.load(path)
    assert err.value.key == key and expected in err.value.reason
    code = main(["train", "--config", str(path), "--run-dir", str(tmp_path / "r")])
    out = capsys.readouterr().err
    assert code == 2
    assert key in out and "Traceback" not in out
    assert len(out.strip().splitlines()) == 1
    assert not (tmp_path / "r").exists()


def test_the_carry_pose_follows_the_perception_table() -> None:
    """carry_height_m of [perception] sets the perceived s3 carry pose's height over the table."""
    world = SimWorld(seed=3)
    for height in (0.40, 0.55):
        config = RunConfig.from_mapping(
            {
                "perception": {"carry_height_m": height},
                "sim": {"observer": "perception"},
            }
        )
        loop = Loop(config, world)
        world.reset(seed=3, start_step=4)
        obs = loop.observe()
        assert obs.state is TaskState.OBJECT_IN_OPENING
        (carry,) = obs.complementary_points
        assert carry.position_m is not None
        assert math.isclose(carry.position_m[2], world.table_z_m + height)
