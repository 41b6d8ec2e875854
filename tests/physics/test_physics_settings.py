"""The run config's ``[physics]`` section: loaded like the other sections, bad values named."""

from __future__ import annotations

import dataclasses

import pytest

from bagbot.cli.main import main
from bagbot.config import RunConfig
from bagbot.physics.settings import BOUNDS, SWITCHES, PhysicsSettings
from plugins.errors import ConfigError

TOML = """
world = "mujoco"
[physics]
timestep_s = 0.004
solver_iterations = 12
bag_grid = [7, 8]
arm_kp = 3000.0
arm_kv = 90.0
weld_reach_m = 0.025
settle_s = 0.3
"""


def test_a_physics_section_is_read_from_toml(tmp_path) -> None:
    """dt, solver iterations, grid, servo gains, weld radius and settle time come from [physics]."""
    path = tmp_path / "run.toml"
    path.write_text(TOML)
    config = RunConfig.load(path)
    p = config.physics
    assert (p.timestep_s, p.solver_iterations, p.bag_grid) == (0.004, 12, (7, 8))
    assert (p.arm_kp, p.arm_kv, p.weld_reach_m, p.settle_s) == (
        3000.0,
        90.0,
        0.025,
        0.3,
    )
    assert p.cube_size_m == PhysicsSettings().cube_size_m  # the rest: the defaults
    # it round-trips through the run directory's config.toml
    again = tmp_path / "again.toml"
    again.write_text(config.to_toml())
    assert RunConfig.load(again).physics == p


def test_no_physics_section_gives_the_defaults() -> None:
    """A config without [physics] runs on the defaults of the one dataclass."""
    assert RunConfig.from_mapping({}).physics == PhysicsSettings()


@pytest.mark.parametrize(
    ("key", "value", "expected"),
    [
        ("timestep_s", 0.5, "[0.0005, 0.01]"),
        ("timestep_s", "2 ms", "a finite number"),
        ("solver_iterations", 2.5, "an integer"),
        ("solver_iterations", 0, "[1, 1000]"),
        ("arm_kp", float("nan"), "a finite number"),
        ("weld_reach_m", -0.01, "[0, 0.1]"),
        ("settle_s", True, "a finite number"),
        ("bag_grid", [3, 9], "two integers in [4, 40]"),
        ("bag_grid", [9], "two integers in [4, 40]"),
        ("sleep", 1, "true/false"),
        ("solver", "pgs", "one of cg, newton"),
        ("integrator", "euler", "one of implicitfast, discrete"),
        ("bend_young_pa", -1.0, "[0, 1e+10]"),
        ("air_drag", -0.5, "[0, 3]"),
        ("air_drag", 5.0, "[0, 3]"),
        ("table_friction", -0.1, "[0, 10]"),
        ("air_drag", float("inf"), "a finite number"),
        ("bag_opening_m", 0.5, "wider than the bag"),
    ],
)
def test_a_bad_physics_value_is_named(key: str, value: object, expected: str) -> None:
    """A bad [physics] value raises ConfigError naming physics.<key> and what was expected."""
    with pytest.raises(ConfigError) as err:
        RunConfig.from_mapping({"physics": {key: value}}, "run.toml")
    assert err.value.key == f"physics.{key}"
    assert expected in err.value.reason
    assert "run.toml" in str(err.value)


def test_bending_under_the_implicit_integrator_is_refused() -> None:
    """Bending elasticity under implicitfast is refused by name (MuJoCo integrates it only in discrete)."""
    with pytest.raises(ConfigError) as err:
        RunConfig.from_mapping(
            {"physics": {"bend_young_pa": 1e6, "integrator": "implicitfast"}},
            "run.toml",
        )
    assert err.value.key == "physics.bend_young_pa"
    assert 'integrator = "discrete"' in err.value.reason


def test_an_unknown_physics_key_lists_the_known_ones() -> None:
    """A misspelt key is refused by name, with the accepted keys."""
    with pytest.raises(ConfigError) as err:
        RunConfig.from_mapping({"physics": {"time_step": 0.002}})
    assert err.value.key == "physics.time_step"
    assert "timestep_s" in err.value.reason


def test_every_setting_has_a_range_or_is_a_switch() -> None:
    """No [physics] field escapes the checks: bounds, a switch, the grid or the solver's choice."""
    names = {f.name for f in dataclasses.fields(PhysicsSettings)}
    assert names == set(BOUNDS) | set(SWITCHES) | {
        "bag_grid",
        "solver",
        "integrator",
        "cell_config",
    }
    for name, (low, high, _) in BOUNDS.items():
        assert low <= getattr(PhysicsSettings(), name) <= high, name


def test_the_cli_refuses_a_bad_physics_value_in_one_line(tmp_path, capsys) -> None:
    """`bagbot train --config` with a bad [physics] value: one line naming it, exit code 2."""
    path = tmp_path / "run.toml"
    path.write_text("[physics]\nsolver_iterations = 0\n")
    code = main(["train", "--config", str(path), "--run-dir", str(tmp_path / "r")])
    err = capsys.readouterr().err
    assert code == 2
    assert "physics.solver_iterations" in err and "Traceback" not in err
    assert len(err.strip().splitlines()) == 1
    assert not (tmp_path / "r").exists()


def test_the_mujoco_world_is_built_from_the_physics_section() -> None:
    """`--world mujoco` takes dt and the grid from [physics] (the model has them)."""
    pytest.importorskip(
        "mujoco", reason="the [physics] extra (mujoco) is not installed"
    )
    from bagbot.physics.factory import make_physics_world

    config = RunConfig.from_mapping(
        {"world": "mujoco", "physics": {"timestep_s": 0.004, "bag_grid": [5, 6]}}
    )
    world = make_physics_world(config, seed=0)
    try:
        assert world.sim.model.opt.timestep == 0.004
        # two 5 x 6 panels sharing both side columns and the bottom row
        assert len(world.sim.bag.points_m) == 5 * 6 + 3 * 5
    finally:
        world.close()


def test_bending_elasticity_reaches_the_model() -> None:
    """bend_young_pa under the discrete integrator gives the cloth bending terms; 0 gives none."""
    pytest.importorskip(
        "mujoco", reason="the [physics] extra (mujoco) is not installed"
    )
    import mujoco
    import numpy as np

    from bagbot.physics.settings import PhysicsSettings
    from bagbot.physics.sim import CellSim
    from motion.cell import Cell
    from perception.geometry import default_camera

    limp = CellSim(Cell(), default_camera(), PhysicsSettings())
    stiff = CellSim(
        Cell(),
        default_camera(),
        PhysicsSettings(integrator="discrete", bend_young_pa=1e6),
    )
    assert limp.model.opt.integrator == int(mujoco.mjtIntegrator.mjINT_IMPLICITFAST)
    assert stiff.model.opt.integrator == int(mujoco.mjtIntegrator.mjINT_DISCRETE)
    assert not np.any(limp.model.flex_bending)
    assert np.any(stiff.model.flex_bending)
    # the discrete integrator takes no edge damping
    assert float(stiff.model.flex_edgedamping[0]) == 0.0


@pytest.mark.parametrize(
    ("bag", "physics", "expected"),
    [
        ("bag1", {}, None),
        ("bag2", {}, "set [physics] bag_width_m = 0.25 and bag_opening_m = 0.25"),
        ("bag2", {"bag_width_m": 0.25, "bag_opening_m": 0.25}, None),
        ("bag3", {}, "cannot be modelled"),
    ],
)
def test_the_physics_bag_must_have_the_profiles_size(
    bag: str, physics: dict, expected: str | None
) -> None:
    """A profile's width and opening (Table 5) against the modelled bag: refused by sim.bag with the fix."""
    pytest.importorskip(
        "mujoco", reason="the [physics] extra (mujoco) is not installed"
    )
    from bagbot.physics.bag_size import check_bag_size
    from perception.profiles import load_profile

    settings = PhysicsSettings(**physics)
    if expected is None:
        check_bag_size(settings, load_profile(bag))
        return
    with pytest.raises(ConfigError) as err:
        check_bag_size(settings, load_profile(bag))
    assert err.value.key == "sim.bag" and expected in err.value.reason


def test_a_profile_without_a_size_is_not_checked() -> None:
    """A TOML profile that gives no width or opening (0) is taken as it is."""
    pytest.importorskip(
        "mujoco", reason="the [physics] extra (mujoco) is not installed"
    )
    from bagbot.physics.bag_size import check_bag_size
    from perception.profiles import load_profile

    sizeless = dataclasses.replace(load_profile("bag2"), width_m=0.0)
    check_bag_size(PhysicsSettings(), sizeless)


def test_train_on_bag3_is_refused_before_a_run_directory(tmp_path, capsys) -> None:
    """`bagbot train --world mujoco --bag bag3`: one line naming sim.bag, exit 2, no run directory."""
    pytest.importorskip(
        "mujoco", reason="the [physics] extra (mujoco) is not installed"
    )
    run = tmp_path / "r"
    argv = ["train", "--world", "mujoco", "--bag", "bag3", "--run-dir", str(run)]
    assert main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "sim.bag" in err[0] and "bag3" in err[0], err
    assert not run.exists()


def test_the_physics_world_is_built_and_planned_on_its_cell_config(tmp_path) -> None:
    """[physics] cell_config with gripper = "2f85": the world's fingers, its cell and the run's cell are the 2F-85's."""
    pytest.importorskip(
        "mujoco", reason="the [physics] extra (mujoco) is not installed"
    )
    import mujoco

    from bagbot.cell_config import run_cell
    from bagbot.physics.factory import make_physics_world

    cell_file = tmp_path / "cell.toml"
    cell_file.write_text('[cell]\ngripper = "2f85"\ntable_margin_m = 0.02\n')
    config = RunConfig.from_mapping(
        {"world": "mujoco", "physics": {"cell_config": str(cell_file)}}
    )
    world = make_physics_world(config)
    try:
        assert world.cell.gripper == "2f85" and world.cell.table_margin_m == 0.02
        names = {
            mujoco.mj_id2name(world.sim.model, mujoco.mjtObj.mjOBJ_GEOM, g)
            for g in world.sim.geoms.fingertips
        }
        assert names == {"fingertip_left_open", "fingertip_right_open"}
        assert run_cell(config) == world.cell
    finally:
        world.close()


@pytest.mark.parametrize(
    ("value", "expected"), [(3, "not a path"), ("/nonexistent/cell.toml", "not found")]
)
def test_a_bad_physics_cell_config_is_named(tmp_path, capsys, value, expected) -> None:
    """A cell_config that is not a string or not a file: one line naming physics.cell_config, exit 2."""
    pytest.importorskip(
        "mujoco", reason="the [physics] extra (mujoco) is not installed"
    )
    path = tmp_path / "run.toml"
    path.write_text(f"[physics]\ncell_config = {value!r}\n".replace("'", '"'))
    run = tmp_path / "r"
    code = main(
        ["train", "--world", "mujoco", "--config", str(path), "--run-dir", str(run)]
    )
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1, err
    assert "physics.cell_config" in err[0] and expected in err[0], err
    assert not run.exists()


def test_a_relative_cell_config_is_kept_absolute(tmp_path, monkeypatch) -> None:
    """cell_config = "cell.toml" is read from the current folder and recorded absolute (a resume elsewhere reads the same file)."""
    monkeypatch.chdir(tmp_path)
    settings = PhysicsSettings(cell_config="cell.toml")
    assert settings.cell_config == str(tmp_path / "cell.toml")
    again = PhysicsSettings.from_dict(settings.to_dict())
    assert again.cell_config == settings.cell_config


def test_an_experiment_on_the_physics_world_checks_every_bag_before_any_row(
    tmp_path, capsys, monkeypatch
) -> None:
    """`bagbot experiment paper --world mujoco --bags bag3`: refused at once, no row run, nothing written."""
    from bagbot import experiments

    def no_row(*args: object, **kwargs: object) -> None:
        raise AssertionError("a row ran before the refusal")

    monkeypatch.setattr(experiments, "_train_eval", no_row)
    out = tmp_path / "out"
    argv = ["experiment", "paper", "--world", "mujoco", "--bags", "bag3"]
    argv += ["--budgets", "1", "--seeds", "1", "--learners", "pi-learning"]
    assert main([*argv, "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "sim.bag" in err[0] and "bag3" in err[0], err
    assert not out.exists()
