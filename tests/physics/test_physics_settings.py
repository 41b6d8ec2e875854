"""The run config's ``[physics]`` section: loaded like the other sections, bad values named."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from bagbot.cli.main import main
from bagbot.config import RunConfig
from bagbot.physics.settings import BOUNDS, PROFILE_SIZES, SWITCHES, PhysicsSettings
from plugins.errors import ConfigError, StateFileError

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
        ("bag_width_m", 0.01, "[0.05, 1], nor 0 (the bag profile's)"),
        ("bag_opening_m", False, "a finite number"),
        ("fold_levels", 0, "[1, 50]"),
        ("fold_levels", 1.5, "an integer"),
    ],
)
def test_a_bad_physics_value_is_named(key: str, value: object, expected: str) -> None:
    """A bad [physics] value raises ConfigError naming physics.<key> and what was expected."""
    with pytest.raises(ConfigError) as err:
        RunConfig.from_mapping({"physics": {key: value}}, "run.toml")
    assert err.value.key == f"physics.{key}"
    assert expected in err.value.reason
    assert "run.toml" in str(err.value)


def test_an_opening_wider_than_the_bag_is_refused() -> None:
    """Both sizes given, the opening longer than the width: refused by physics.bag_opening_m."""
    with pytest.raises(ConfigError) as err:
        RunConfig.from_mapping(
            {"physics": {"bag_width_m": 0.3, "bag_opening_m": 0.5}}, "run.toml"
        )
    assert err.value.key == "physics.bag_opening_m"
    assert "wider than the bag" in err.value.reason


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
        value = getattr(PhysicsSettings(), name)
        if name in PROFILE_SIZES:
            assert value == 0, name  # the bag profile's
            continue
        assert low <= value <= high, name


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
        {"world": "mujoco", "physics": {"timestep_s": 0.005, "bag_grid": [5, 6]}}
    )
    world = make_physics_world(config, seed=0)
    try:
        assert world.sim.model.opt.timestep == 0.005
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
        ("bag1", {}, (0.35, 0.30)),
        ("bag2", {}, (0.25, 0.25)),
        ("bag2", {"bag_width_m": 0.25, "bag_opening_m": 0.25}, (0.25, 0.25)),
        ("bag2", {"bag_opening_m": 0.245}, (0.25, 0.245)),
        ("bag2", {"bag_width_m": 0.35}, "sets bag_width_m = 0.35: leave"),
        ("bag1", {"bag_opening_m": 0.25}, "sets bag_opening_m = 0.25: leave"),
        ("bag3", {}, "cannot be modelled"),
    ],
)
def test_the_physics_bag_takes_the_profiles_size(
    bag: str, physics: dict, expected: tuple[float, float] | str
) -> None:
    """Sizes left at 0 are the profile's (Table 5); a given one must be it, or sim.bag is refused with the fix."""
    pytest.importorskip(
        "mujoco", reason="the [physics] extra (mujoco) is not installed"
    )
    from bagbot.physics.bag_size import sized_for_bag
    from perception.profiles import load_profile

    settings = PhysicsSettings(**physics)
    if isinstance(expected, tuple):
        sized = sized_for_bag(settings, load_profile(bag))
        assert (sized.bag_width_m, sized.bag_opening_m) == pytest.approx(expected)
        return
    with pytest.raises(ConfigError) as err:
        sized_for_bag(settings, load_profile(bag))
    assert err.value.key == "sim.bag" and expected in err.value.reason


def test_a_profile_without_a_size_is_not_checked() -> None:
    """A TOML profile that gives no width (0) keeps its opening, with Bag 1's width, or [physics]'s sizes."""
    pytest.importorskip(
        "mujoco", reason="the [physics] extra (mujoco) is not installed"
    )
    from bagbot.physics.bag_size import sized_for_bag
    from perception.profiles import load_profile

    sizeless = dataclasses.replace(load_profile("bag2"), width_m=0.0)
    sized = sized_for_bag(PhysicsSettings(), sizeless)
    assert (sized.bag_width_m, sized.bag_opening_m) == (0.35, sizeless.opening_length_m)
    given = PhysicsSettings(bag_width_m=0.5, bag_opening_m=0.4)
    with pytest.raises(ConfigError, match=r"bag_opening_m = 0\.4"):
        sized_for_bag(given, sizeless)  # the opening it gives is not [physics]'s
    sized = sized_for_bag(PhysicsSettings(bag_width_m=0.5), sizeless)
    assert (sized.bag_width_m, sized.bag_opening_m) == (0.5, sizeless.opening_length_m)
    neither = dataclasses.replace(sizeless, opening_length_m=0.0)
    sized = sized_for_bag(given, neither)
    assert (sized.bag_width_m, sized.bag_opening_m) == (0.5, 0.4)


def test_a_profile_size_out_of_the_models_range_names_the_bag() -> None:
    """A profile 4 cm wide: refused naming sim.bag and the range, not a physics key the user never set."""
    pytest.importorskip(
        "mujoco", reason="the [physics] extra (mujoco) is not installed"
    )
    from bagbot.physics.bag_size import sized_for_bag
    from perception.profiles import load_profile

    tiny = dataclasses.replace(
        load_profile("bag1"), width_m=0.04, opening_length_m=0.03
    )
    with pytest.raises(ConfigError) as err:
        sized_for_bag(PhysicsSettings(), tiny)
    assert err.value.key == "sim.bag"
    assert "bag_width_m = 0.04" in str(err.value) and "0.05 to 1 m" in str(err.value)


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


@pytest.mark.parametrize(
    ("physics", "cell", "held"),
    [
        ("timestep_s = 0.003", "", "held 3 steps (0.009 s)"),
        ("timestep_s = 0.007", "", "held 1 step (0.007 s)"),
        ("", "driver_rate_hz = 7", "driver_rate_hz = 7"),
    ],
)
def test_a_time_step_that_does_not_divide_the_driver_period_is_refused(
    tmp_path, capsys, physics: str, cell: str, held: str
) -> None:
    """A step the driver's period is no whole number of: one line naming physics.timestep_s, no run."""
    pytest.importorskip(
        "mujoco", reason="the [physics] extra (mujoco) is not installed"
    )
    text = f"[physics]\n{physics}\n"
    if cell:
        (tmp_path / "cell.toml").write_text(f"[cell]\n{cell}\n")
        text += f'cell_config = "{tmp_path / "cell.toml"}"\n'
    (tmp_path / "run.toml").write_text(text)
    run = tmp_path / "r"
    argv = ["train", "--world", "mujoco", "--config", str(tmp_path / "run.toml")]
    assert main([*argv, "--run-dir", str(run)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "physics.timestep_s" in err[0] and held in err[0], err
    assert not run.exists()


def test_a_world_of_an_older_run_with_such_a_step_is_built_with_a_warning(
    caplog,
) -> None:
    """A run made before the check (4 ms at 100 Hz) resumes: its world is built, and a warning says why."""
    pytest.importorskip(
        "mujoco", reason="the [physics] extra (mujoco) is not installed"
    )
    from bagbot.physics.world import PhysicsWorld

    with caplog.at_level("WARNING", logger="bagbot.physics.world"):
        world = PhysicsWorld(
            settings=PhysicsSettings(timestep_s=0.004, bag_grid=(5, 6))
        )
    try:
        assert world.sim.model.opt.timestep == 0.004
    finally:
        world.close()
    assert any("physics.timestep_s" in r.getMessage() for r in caplog.records)


def test_a_time_step_that_divides_the_driver_period_is_taken() -> None:
    """0.0025 s and 0.005 s divide 10 ms; 0.001 s divides a 250 Hz driver's 4 ms."""
    from bagbot.physics.settings import check_driver_period

    for step, rate in ((0.0025, 100.0), (0.005, 100.0), (0.001, 250.0), (0.002, 100.0)):
        check_driver_period(PhysicsSettings(timestep_s=step), rate)


@pytest.mark.parametrize(
    ("content", "expected"),
    [
        ("[cell]\ntable_z_m = nan\n", "[cell]: table_z_m: nan is invalid"),
        ("[cell]\ndriver_rate_hz = 0\n", "[cell]: driver_rate_hz: 0"),
        ("cell = 5\n", "cell: expected a table [cell], got 5"),
    ],
)
def test_a_bad_value_in_the_cell_file_names_the_file_and_the_key(
    tmp_path, capsys, content: str, expected: str
) -> None:
    """A cell file's range error or a non-table [cell]: one line naming that file and the key."""
    pytest.importorskip(
        "mujoco", reason="the [physics] extra (mujoco) is not installed"
    )
    cell = tmp_path / "cell.toml"
    cell.write_text(content)
    (tmp_path / "run.toml").write_text(f'[physics]\ncell_config = "{cell}"\n')
    run = tmp_path / "r"
    argv = ["train", "--world", "mujoco", "--config", str(tmp_path / "run.toml")]
    assert main([*argv, "--run-dir", str(run)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and str(cell) in err[0] and expected in err[0], err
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


def test_the_world_for_bag2_builds_bag2s_cloth() -> None:
    """`--bag bag2` with no size in [physics]: the world's cloth is Bag 2's 25 cm, and its info says so."""
    pytest.importorskip(
        "mujoco", reason="the [physics] extra (mujoco) is not installed"
    )
    from bagbot.physics.world import PhysicsWorld

    world = PhysicsWorld(bag="bag2")
    try:
        mesh = world.sim.bag
        assert mesh is not None and mesh.width_m == pytest.approx(0.25)
        assert np.ptp(mesh.points_m[:, 0]) == pytest.approx(0.25)  # across, m
        settings = world.info()["settings"]
        assert (settings["bag_width_m"], settings["bag_opening_m"]) == (0.25, 0.25)
    finally:
        world.close()


def test_a_resumed_world_refuses_another_cell_by_name() -> None:
    """The world state holds the cell: a changed field is a ConfigError naming physics.cell_config (resume and evaluate); the same cell loads."""
    pytest.importorskip(
        "mujoco", reason="the [physics] extra (mujoco) is not installed"
    )
    import json

    from bagbot.physics.world import PhysicsWorld

    world = PhysicsWorld()
    try:
        saved = json.loads(json.dumps(world.state_dict()))  # as a checkpoint holds it
        world.load_state_dict(saved)
        older = {k: v for k, v in saved.items() if k != "cell"}
        world.load_state_dict(older)  # saved before the world recorded its cell
        saved["cell"]["table_margin_m"] = 0.015
        saved["cell"]["gripper"] = "2f85"
        with pytest.raises(ConfigError) as err:
            world.load_state_dict(saved)
        assert err.value.key == "physics.cell_config"
        assert "gripper '2f85' -> '3f'" in err.value.reason
        assert "table_margin_m 0.015 -> 0.03" in err.value.reason
        # bagbot evaluate's check of the run's checkpoint: the same refusal
        world.check_run_state(older)
        with pytest.raises(ConfigError, match="gripper '2f85' -> '3f'"):
            world.check_run_state(saved)
        saved["cell"] = "3f"
        with pytest.raises(StateFileError):
            world.load_state_dict(saved)
    finally:
        world.close()


def test_a_run_saved_before_home_q_rad_existed_is_refused_on_a_cell_that_sets_one() -> (
    None
):
    """A checkpoint's cell without home_q_rad had the default home: a cell file setting one now is a change, named."""
    pytest.importorskip(
        "mujoco", reason="the [physics] extra (mujoco) is not installed"
    )
    import json

    from bagbot.physics.world import PhysicsWorld
    from motion.cell import Cell

    world = PhysicsWorld()
    try:
        older = json.loads(json.dumps(world.state_dict()))
        del older["cell"]["home_q_rad"]  # as a version before the key saved it
        world.load_state_dict(older)  # the default cell: the same home
    finally:
        world.close()
    home = (-0.7, 0.5, 0.0, -1.05, 0.0, 1.6, 0.0)
    world = PhysicsWorld(cell=Cell(home_q_rad=home))
    try:
        with pytest.raises(ConfigError, match="home_q_rad None -> ") as err:
            world.load_state_dict(older)
        assert err.value.key == "physics.cell_config"
    finally:
        world.close()


@pytest.mark.parametrize("table_z_m", [0.0, -0.05])
def test_a_reused_set_up_is_placed_in_the_bags_frame(
    table_z_m: float, monkeypatch: pytest.MonkeyPatch
) -> None:
    """With the opening and settling skipped, the reused step-3 bag is the flat layout at the pose, on any table height."""
    pytest.importorskip(
        "mujoco", reason="the [physics] extra (mujoco) is not installed"
    )
    from bagbot.physics.world import PhysicsWorld
    from motion.cell import Cell

    world = PhysicsWorld(cell=Cell(table_z_m=table_z_m))
    try:
        # geometry only: what is made once is the flat layout itself
        monkeypatch.setattr(world, "open_mouth", lambda yaw_rad: None)
        monkeypatch.setattr(world.driver, "hold", lambda seconds: None)
        world.reset(seed=7, start_step=3)
        shift = np.array([world.pose["x_m"], world.pose["y_m"]]) - world.table_center_m
        sim = world.sim
        n = len(sim.bag_bodies)
        offsets = sim.data.qpos[sim.bag_qpos0 : sim.bag_qpos0 + 3 * n].reshape(-1, 3)
        want = world.layout_offsets(3, shift, world.pose["yaw_rad"])
        assert np.allclose(offsets, want, atol=1e-9)
        assert sim.bag_positions()[:, 2].min() > table_z_m  # on the table, not in it
    finally:
        world.close()


def test_a_reused_folded_set_up_is_made_once_per_fold_level_and_placed_at_the_pose(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """physics.fold_levels: step 1's fold snaps to a level, each level's bag is made once, and placed it is the fold's layout at the pose."""
    pytest.importorskip(
        "mujoco", reason="the [physics] extra (mujoco) is not installed"
    )
    import bagbot.physics.world as world_module
    from bagbot.physics.world import PhysicsWorld

    settings = dataclasses.replace(PhysicsSettings(), fold_levels=2)
    world = PhysicsWorld(settings=settings, fold_range_m=(0.02, 0.06))
    made: list[float] = []
    real = world_module.make_folded_set_up

    def counted(w: PhysicsWorld, fold_v_m: float):
        made.append(fold_v_m)
        return real(w, fold_v_m)

    try:
        # geometry only: with no settling, what is made is the fold's layout itself
        monkeypatch.setattr(world_module, "make_folded_set_up", counted)
        monkeypatch.setattr(world.driver, "hold", lambda seconds: None)
        seen = set()
        for seed in range(8):
            world.reset(seed=seed, start_step=1)
            fold = world.pose["fold_v_m"]
            assert fold in (0.02, 0.06), fold
            seen.add(fold)
            shift = (
                np.array([world.pose["x_m"], world.pose["y_m"]]) - world.table_center_m
            )
            sim = world.sim
            n = len(sim.bag_bodies)
            got = sim.data.qpos[sim.bag_qpos0 : sim.bag_qpos0 + 3 * n].reshape(-1, 3)
            want = world.layout_offsets(1, shift, world.pose["yaw_rad"], fold)
            assert np.allclose(got, want, atol=1e-9), seed
        assert sorted(made) == sorted(seen), "each level made once, when first drawn"
        assert len(seen) == 2
        assert world.info()["made_set_ups"] == [
            "step 1, fold 0.02 m",
            "step 1, fold 0.06 m",
        ]
    finally:
        world.close()


def test_a_made_set_up_that_does_not_fall_asleep_is_named_in_a_warning(
    caplog: pytest.LogCaptureFixture,
) -> None:
    """A folded level still moving when physics.setup_sleep_s runs out: kept for the run, with a warning naming the fold and the key."""
    pytest.importorskip(
        "mujoco", reason="the [physics] extra (mujoco) is not installed"
    )
    import logging

    from bagbot.physics.setups import make_folded_set_up
    from bagbot.physics.world import PhysicsWorld

    settings = dataclasses.replace(PhysicsSettings(), settle_s=0.0, setup_sleep_s=0.01)
    world = PhysicsWorld(settings=settings)
    try:
        with caplog.at_level(logging.WARNING, logger="bagbot.physics.setups"):
            made = make_folded_set_up(world, 0.04)
        assert np.any(made.velocities_m_s), "a just-folded heap moves"
        assert "fold line 0.04 m" in caplog.text
        assert "physics.setup_sleep_s = 0.01 s" in caplog.text
    finally:
        world.close()


def test_without_reused_set_ups_the_fold_is_drawn_over_the_whole_range() -> None:
    """reuse_setups = false: step 1's fold line is the continuous draw, made at each episode as before."""
    pytest.importorskip(
        "mujoco", reason="the [physics] extra (mujoco) is not installed"
    )
    from bagbot.physics.world import PhysicsWorld

    settings = dataclasses.replace(
        PhysicsSettings(), reuse_setups=False, settle_s=0.0, setup_sleep_s=0.0
    )
    world = PhysicsWorld(settings=settings)
    try:
        folds = set()
        for seed in range(3):
            world.reset(seed=seed, start_step=1)
            folds.add(world.pose["fold_v_m"])
            assert 0.02 <= world.pose["fold_v_m"] <= 0.06
        assert len(folds) == 3 and not world._folded
    finally:
        world.close()


def test_a_numpy_zero_size_is_the_profiles() -> None:
    """bag_width_m = numpy 0.0 (a config built in code) means the profile's size, as 0 does; True is no number."""
    assert PhysicsSettings(bag_width_m=np.float64(0.0)).bag_width_m == 0.0
    with pytest.raises(ConfigError, match=r"physics\.bag_width_m"):
        PhysicsSettings(bag_width_m=True)


def test_settling_until_asleep_stops_when_the_bag_sleeps_and_is_off_without_sleep() -> (
    None
):
    """settle_asleep: a flat bag MuJoCo put to sleep is at rest; sleep off or setup_sleep_s = 0 waits for nothing."""
    pytest.importorskip(
        "mujoco", reason="the [physics] extra (mujoco) is not installed"
    )
    from bagbot.physics.setups import settle_asleep
    from bagbot.physics.world import PhysicsWorld

    world = PhysicsWorld(seed=0)  # step 2's flat bag, settled: asleep
    try:
        before = world.sim.time_s
        assert settle_asleep(world) and world.sim.time_s == before
        assert not np.any(world.sim.bag_velocities())
    finally:
        world.close()
    for change in ({"sleep": False}, {"setup_sleep_s": 0.0}):
        settings = dataclasses.replace(PhysicsSettings(), **change)
        world = PhysicsWorld(settings=settings, seed=0)
        try:
            before = world.sim.time_s
            assert not settle_asleep(world) and world.sim.time_s == before
        finally:
            world.close()
