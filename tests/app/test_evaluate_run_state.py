"""`bagbot evaluate` and `--resume` let the world check it stands for the trained run's (the checkpoint's world state)."""

from __future__ import annotations

import json
import logging
from pathlib import Path

import pytest

from bagbot.checkpoint import CHECKPOINT_NAME
from bagbot.cli.main import main
from bagbot.sim.world import SimWorld
from plugins.errors import ConfigError


@pytest.fixture(scope="module")
def trained(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A finished sim run of one step per state (oracle, planning skipped: fast)."""
    folder = tmp_path_factory.mktemp("evaluate_run_state")
    cfg = folder / "run.toml"
    cfg.write_text(
        '[sim]\nobserver = "oracle"\nplanning = "skip"\n[train]\nsteps_per_state = 1\n'
    )
    run = folder / "run"
    assert main(["train", "--config", str(cfg), "--run-dir", str(run)]) == 0
    return run


def test_a_world_that_refuses_the_runs_state_stops_evaluate_and_is_closed(
    trained: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    """The checkpoint's world state reaches check_run_state; its ConfigError is one line, exit 2, the world closed."""
    seen: list[object] = []
    closed: list[bool] = []

    def check(self: SimWorld, state: object) -> None:
        seen.append(state)
        raise ConfigError("[physics]", "the run started on another cell", key="k.x")

    monkeypatch.setattr(SimWorld, "check_run_state", check, raising=False)
    monkeypatch.setattr(SimWorld, "close", lambda self: closed.append(True))
    capsys.readouterr()
    assert main(["evaluate", str(trained), "--attempts", "1"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "another cell" in err[0] and "k.x" in err[0], err
    saved = json.loads((trained / CHECKPOINT_NAME).read_text())["world"]
    assert seen == [saved]
    assert closed == [True]


def test_a_world_that_takes_the_runs_state_evaluates(
    trained: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    """A check that passes: the evaluation runs and prints its table."""
    seen: list[object] = []
    monkeypatch.setattr(
        SimWorld, "check_run_state", lambda self, s: seen.append(s), raising=False
    )
    capsys.readouterr()
    assert main(["evaluate", str(trained), "--attempts", "1"]) == 0
    assert "from step 1" in capsys.readouterr().out
    assert len(seen) == 1


def test_another_world_than_the_runs_is_not_checked(trained: Path) -> None:
    """The run's world state is offered only to the run's own world (a --world change is the user's choice)."""
    from bagbot.cli.evaluate_cmd import run_world_state_for
    from bagbot.run_dir import load_run_config

    config = load_run_config(trained)
    saved = json.loads((trained / CHECKPOINT_NAME).read_text())["world"]
    assert run_world_state_for(trained, config) == saved
    assert run_world_state_for(trained, config.replace(world="mujoco")) is None


def test_a_run_without_a_readable_checkpoint_is_evaluated_with_a_warning(
    trained: Path,
    tmp_path: Path,
    caplog: pytest.LogCaptureFixture,
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """No checkpoint (a learner copied without it): nothing to check against, logged, the evaluation runs."""
    import shutil

    run = tmp_path / "copy"
    shutil.copytree(trained, run)
    (run / CHECKPOINT_NAME).unlink()
    called: list[object] = []
    monkeypatch.setattr(
        SimWorld, "check_run_state", lambda self, s: called.append(s), raising=False
    )
    with caplog.at_level(logging.WARNING, logger="bagbot.cli.evaluate_cmd"):
        assert main(["evaluate", str(run), "--attempts", "1"]) == 0
    assert "not checked" in caplog.text
    assert called == []


def test_a_world_state_refused_by_config_on_resume_stays_a_config_error(
    trained: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """--resume: a world refusing its state for the config (the physics cell) raises that ConfigError, key kept, not a damaged-checkpoint error."""
    import shutil

    from bagbot.resume import open_resume

    run = tmp_path / "copy"
    shutil.copytree(trained, run)

    def refuse(self: SimWorld, state: object) -> None:
        raise ConfigError("[physics]", "the run started on another cell", key="k.x")

    monkeypatch.setattr(SimWorld, "load_state_dict", refuse)
    with pytest.raises(ConfigError) as err:
        open_resume(run)
    assert err.value.key == "k.x"


def test_a_checkpoint_whose_world_state_is_not_a_table_is_not_checked_and_says_so(
    trained: Path, tmp_path: Path, caplog: pytest.LogCaptureFixture
) -> None:
    """A checkpoint with "world": 3: nothing to check against, a warning naming the value, no error."""
    import shutil

    from bagbot.cli.evaluate_cmd import run_world_state_for
    from bagbot.run_dir import load_run_config

    run = tmp_path / "damaged"
    shutil.copytree(trained, run)
    path = run / CHECKPOINT_NAME
    document = json.loads(path.read_text())
    document["world"] = 3
    path.write_text(json.dumps(document))
    with caplog.at_level(logging.WARNING, logger="bagbot.cli.evaluate_cmd"):
        assert run_world_state_for(run, load_run_config(run)) is None
    assert "world state is 3, expected a table" in caplog.text
