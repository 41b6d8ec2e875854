"""The train / evaluate / experiment / demo commands on the sim world."""

import json
import sys
from pathlib import Path

import pytest

from bagbot.cli.main import main

sys.path.insert(0, str(Path(__file__).parent))  # the test helpers (cell_world)

QUICK = ["--observer", "oracle", "--planning", "skip"]


def test_train_then_evaluate_json(tmp_path, capsys):
    """`bagbot train --json` trains and reports; `bagbot evaluate RUN_DIR --json` evaluates it."""
    run_dir = tmp_path / "run"
    assert (
        main(
            [
                "train",
                *QUICK,
                "--steps-per-state",
                "3",
                "--seed",
                "2",
                "--run-dir",
                str(run_dir),
                "--json",
            ]
        )
        == 0
    )
    summary = json.loads(capsys.readouterr().out)
    assert summary["steps"] == 12 and summary["finished"]
    assert summary["robot_time_s"] > 0
    assert main(["evaluate", str(run_dir), "--attempts", "2", "--json"]) == 0
    result = json.loads(capsys.readouterr().out)
    assert result["attempts"] == 2 and set(result["per_step"]) == {"1", "2", "3", "4"}


def test_train_reads_a_toml_config(tmp_path, capsys):
    """--config sets what the flags set; flags override it."""
    config = tmp_path / "run.toml"
    config.write_text(
        '[train]\nsteps_per_state = 2\nseed = 4\n[sim]\nobserver = "oracle"\nplanning = "skip"\n'
    )
    assert (
        main(
            [
                "train",
                "--config",
                str(config),
                "--seed",
                "5",
                "--run-dir",
                str(tmp_path / "r"),
                "--json",
            ]
        )
        == 0
    )
    summary = json.loads(capsys.readouterr().out)
    assert summary["steps"] == 8 and summary["seed"] == 5


def test_train_human_readable_output(tmp_path, capsys):
    """Without --json, train prints the per-state table and the robot-time estimate."""
    assert (
        main(
            [
                "train",
                *QUICK,
                "--steps-per-state",
                "2",
                "--run-dir",
                str(tmp_path / "r"),
            ]
        )
        == 0
    )
    out = capsys.readouterr().out
    assert "mean reward" in out and "paper: 173 min for 400 steps" in out


def test_bad_input_exits_2(tmp_path, capsys):
    """Bad values, a missing checkpoint, an unknown learner: one line, exit code 2."""
    assert (
        main(
            [
                "train",
                *QUICK,
                "--steps-per-state",
                "0",
                "--run-dir",
                str(tmp_path / "a"),
            ]
        )
        == 2
    )
    assert "--steps-per-state" in capsys.readouterr().err
    assert main(["train", "--resume", str(tmp_path / "missing")]) == 2
    assert "not a run directory" in capsys.readouterr().err
    assert (
        main(["train", *QUICK, "--learner", "nope", "--run-dir", str(tmp_path / "b")])
        == 2
    )
    assert "unknown learner" in capsys.readouterr().err
    assert main(["evaluate", str(tmp_path / "a")]) == 2


def test_experiment_paper_quick(tmp_path, capsys):
    """A one-seed, two-row matrix prints Tables 2-5 with the paper's figures and writes Fig. 6."""
    out_dir = tmp_path / "paper"
    argv = [
        "experiment",
        "paper",
        *QUICK,
        "--seeds",
        "1",
        "--budgets",
        "3",
        "--attempts",
        "2",
        "--learners",
        "pi-learning,ucb1",
        "--bags",
        "bag1,bag2",
        "--out",
        str(out_dir),
    ]
    assert main(argv) == 0
    text = capsys.readouterr().out
    for needle in (
        "Table 2",
        "Table 3",
        "Table 4",
        "Table 5",
        "Ours (3)",
        "UCB1 (3)",
        "(1.9608)",
        "Bag 2",
        "173 min",
    ):
        assert needle in text
    summary = json.loads((out_dir / "summary.json").read_text())
    assert set(summary["rows"]) == {"Ours (3)", "UCB1 (3)"}
    assert (out_dir / "fig6_learning_curves.png").read_bytes()[:4] == b"\x89PNG"


def test_demo_quick_json(tmp_path, capsys):
    """`bagbot demo` with a tiny budget and skip planning runs and writes its outputs."""
    assert (
        main(
            [
                "demo",
                "--budgets",
                "2",
                "--planning",
                "skip",
                "--jobs",
                "1",
                "--out",
                str(tmp_path),
                "--json",
            ]
        )
        == 0
    )
    data = json.loads(capsys.readouterr().out)
    deep = {"DQN (2)", "A2C (2)", "MaskablePPO (2)"}
    ran = set(data["rows"])
    # The deep baselines run with the [baselines] extra, else their rows name its install.
    assert ran - deep == {"Ours (2)", "Q-learning (2)"}
    assert ran & deep == deep or set(data["unavailable"]) == deep
    assert set(data["bags"]) == {"bag1", "bag2", "bag3"}


def test_rows_without_the_extra_name_the_install_command(tmp_path, capsys, monkeypatch):
    """Without the [baselines] extra the DQN row is marked; a footnote names the install."""
    import learners.baselines

    monkeypatch.setattr(learners.baselines, "missing_modules", lambda: ["torch"])
    argv = [
        "experiment",
        "paper",
        *QUICK,
        "--seeds",
        "1",
        "--budgets",
        "100",
        "--attempts",
        "1",
        "--learners",
        "dqn",
        "--bags",
        "",
        "--out",
        str(tmp_path),
    ]
    assert main(argv) == 0
    text = capsys.readouterr().out
    lines = text.splitlines()
    row = next(x for x in lines if x.startswith("DQN (100)"))
    # a short mark in the row, the paper's figure beside it, no install text
    assert row.startswith("DQN (100) *  ") and "(1.03)" in row and "pip" not in row
    notes = [x for x in lines if x.startswith("* not run:")]
    assert len(notes) == 3  # one footnote line under each of Tables 2-4
    assert all("pip install -e '.[baselines]'" in x for x in notes)
    # the first column is as wide as the marked label, not the install text
    rules = [x for x in lines if x.startswith("-----")]
    assert rules and all(len(x.split("  ")[0]) == len("DQN (100) *") for x in rules)
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["rows"] == {} and "DQN (100)" in summary["unavailable"]


@pytest.mark.slow
def test_the_readme_demo(tmp_path, capsys):
    """`bagbot demo` as the README runs it (full loop): Tables 2-5 and the figure."""
    assert main(["demo", "--out", str(tmp_path)]) == 0
    text = capsys.readouterr().out
    for needle in (
        "Table 2",
        "Table 3",
        "Table 4",
        "Table 5",
        "Ours (100)",
        "Q-learning (100)",
        "DQN (100)",
        "A2C (100)",
        "MaskablePPO (100)",
        "173 min",
    ):
        assert needle in text
    assert (tmp_path / "fig6_learning_curves.png").exists()


@pytest.mark.parametrize(
    "flag", [["--host", "10.1.2.3"], ["--insecure"], ["--yes"], ["--tunnel", "op@pc"]]
)
def test_real_cell_flags_on_the_sim_world_are_refused_by_name(
    flag: list[str], tmp_path, capsys
) -> None:
    """``train --world sim --host ...``: the flag would do nothing; exit 2 naming it, no run dir."""
    assert_refused_by_name("sim", flag, "--world real", tmp_path, capsys)


def assert_refused_by_name(
    world: str, flag: list[str], says: str, tmp_path, capsys
) -> None:
    """``bagbot train --world WORLD FLAG`` exits 2 with one line naming the flag and ``says``, no run dir."""
    from bagbot.cli.main import main

    run_dir = tmp_path / "run"
    argv = ["train", "--world", world, "--steps-per-state", "1"]
    assert main([*argv, "--run-dir", str(run_dir), *flag]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and flag[0] in err[0] and says in err[0], err
    assert not run_dir.exists()


def test_train_a_baseline_without_the_extra_exits_2(tmp_path, capsys, monkeypatch):
    """`bagbot train --learner dqn` without the extra: one line with the install command, no run dir."""
    import learners.baselines

    monkeypatch.setattr(learners.baselines, "missing_modules", lambda: ["torch"])
    run_dir = tmp_path / "run"
    code = main(["train", *QUICK, "--learner", "dqn", "--run-dir", str(run_dir)])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1
    assert "[baselines] extra" in err[0] and "pip install -e '.[baselines]'" in err[0]
    assert not run_dir.exists()


@pytest.mark.parametrize("flag", [["--planning", "skip"], ["--observer", "oracle"]])
@pytest.mark.parametrize("world", ["mujoco", "real"])
def test_sim_only_flags_on_another_world_are_refused_by_name(
    flag: list[str], world: str, tmp_path, capsys
) -> None:
    """``train --world mujoco --planning skip``: only the sim world honours it; exit 2 naming it, no run dir."""
    assert_refused_by_name(
        world, flag, f"this run's world is {world!r}", tmp_path, capsys
    )


def test_sim_settings_of_a_config_file_on_another_world_are_said_once(caplog) -> None:
    """[sim] observer = "oracle" in a file: one warning naming both on a world without a model bag, none on the sim world."""
    from cell_world import CellWorld

    from bagbot.config import RunConfig
    from bagbot.pipeline import Loop
    from bagbot.sim.world import SimWorld

    config = RunConfig.from_mapping({"sim": {"observer": "oracle", "planning": "skip"}})
    with caplog.at_level("WARNING", logger="bagbot.pipeline"):
        loop = Loop(config, CellWorld(0.0))
    assert (loop.observer, loop.planning) == ("perception", "full")
    warned = [r.getMessage() for r in caplog.records]
    assert len(warned) == 1 and "'oracle'" in warned[0] and "'skip'" in warned[0]
    caplog.clear()
    with caplog.at_level("WARNING", logger="bagbot.pipeline"):
        Loop(RunConfig(), CellWorld(0.0))
        sim = Loop(config, SimWorld(seed=0))  # the sim world honours both
    assert not caplog.records
    assert (sim.observer, sim.planning) == ("oracle", "skip")
