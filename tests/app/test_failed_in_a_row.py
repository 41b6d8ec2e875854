"""Executions that keep failing stop the run (train.max_failed_in_a_row) instead of failing forever."""

from __future__ import annotations

from pathlib import Path

import pytest

from bagbot.cli.main import main
from bagbot.config import RunConfig
from bagbot.resume import open_resume, resume
from bagbot.run_errors import RunStoppedError
from bagbot.runlog import LOG_NAME, read_log
from bagbot.training import Trainer, failures_in_a_row
from motion.errors import DriverConnectionError
from plugins.errors import ConfigError


def _config(limit: int = 3) -> RunConfig:
    """The sim world, read by its oracle and planned in full, so every step reaches execute."""
    return RunConfig().replace(
        sim={"observer": "oracle"},
        train={"steps_per_state": 1, "max_failed_in_a_row": limit},
    )


def _failing(trainer: Trainer, pattern: list[bool]) -> list[int]:
    """Make the world's execute raise where ``pattern`` says True (then succeed); return the call count."""
    real = trainer.world.execute
    calls = [0]

    def execute(plan):
        calls[0] += 1
        if calls[0] <= len(pattern) and pattern[calls[0] - 1]:
            raise DriverConnectionError("127.0.0.1:30200", "connection lost")
        return real(plan)

    trainer.world.execute = execute
    return calls


def _lose_every_execution(monkeypatch: pytest.MonkeyPatch) -> None:
    """Every execution of the sim world fails as a lost driver connection."""
    from bagbot.sim.world import SimWorld

    def lost(self, plan):
        raise DriverConnectionError("127.0.0.1:30200", "connection lost")

    monkeypatch.setattr(SimWorld, "execute", lost)


def test_three_failures_in_a_row_stop_the_run_after_logging_them(
    tmp_path: Path,
) -> None:
    """The third failed execution in a row raises RunStoppedError; all three are logged; --resume finishes."""
    run = tmp_path / "run"
    trainer = Trainer(_config(), run)
    trainer.open_run_dir(fresh=True)
    _failing(trainer, [True] * 100)
    with pytest.raises(RunStoppedError) as err:
        trainer.run()
    e = err.value
    assert e.failures == 3 and e.path == str(run)
    assert "connection lost" in e.last_message
    assert "3 executions in a row failed" in str(e)
    records = read_log(run / LOG_NAME).records
    assert [r["status"] for r in records] == ["failed"] * 3
    assert all(r["counted"] is False for r in records)
    # the cause fixed (a new world connects), the resumed run finishes
    resumed = resume(run)
    assert resumed.finished()
    statuses = [r["status"] for r in read_log(run / LOG_NAME).records]
    assert statuses[:3] == ["failed"] * 3 and "failed" not in statuses[3:]


def test_a_success_between_failures_starts_the_count_anew(tmp_path: Path) -> None:
    """Two failures, a success, two failures: never three in a row, so the run finishes."""
    trainer = Trainer(_config(), tmp_path / "run")
    trainer.open_run_dir(fresh=True)
    calls = _failing(trainer, [True, True, False, True, True])
    trainer.run()
    assert trainer.finished() and calls[0] >= 6
    assert trainer.totals.failed == 4


def test_a_limit_of_one_stops_at_the_first_failure(tmp_path: Path) -> None:
    """max_failed_in_a_row = 1: the first failed execution stops the run."""
    trainer = Trainer(_config(limit=1), tmp_path / "run")
    trainer.open_run_dir(fresh=True)
    _failing(trainer, [True])
    with pytest.raises(RunStoppedError) as err:
        trainer.run()
    assert err.value.failures == 1


@pytest.mark.parametrize("value", [0, 2.5, "3", True])
def test_a_bad_limit_is_named(value: object) -> None:
    """train.max_failed_in_a_row must be an integer in [1, 1000]."""
    with pytest.raises(ConfigError) as err:
        RunConfig.from_mapping({"train": {"max_failed_in_a_row": value}}, "run.toml")
    assert err.value.key == "train.max_failed_in_a_row"


def test_the_cli_prints_the_stop_in_one_line(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    """`bagbot train` whose executions all fail: exit 2, one line with the count and how to resume."""
    _lose_every_execution(monkeypatch)
    cfg = tmp_path / "run.toml"
    cfg.write_text('[sim]\nobserver = "oracle"\n[train]\nmax_failed_in_a_row = 2\n')
    run = tmp_path / "run"
    code = main(["train", "--config", str(cfg), "--run-dir", str(run)])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2
    assert len(err) == 1, err
    assert "2 executions in a row failed" in err[0]
    assert err[0].endswith(f"; continue with: bagbot train --resume {run}")
    assert len(read_log(run / LOG_NAME).records) == 2


def test_a_killed_run_resumes_with_its_failures_in_a_row(tmp_path: Path) -> None:
    """Two failures, killed, resumed: the next failure is the third in a row and stops the run, as unbroken."""
    run = tmp_path / "run"
    trainer = Trainer(_config(), run)
    trainer.open_run_dir(fresh=True)
    _failing(trainer, [True, True])
    trainer.run(max_records=2)  # stands for the kill: both records are checkpointed
    resumed = open_resume(run).trainer
    assert resumed.failed_in_a_row == 2
    _failing(resumed, [True])
    with pytest.raises(RunStoppedError):
        resumed.run()
    # a stopped run resumes with the count anew (the operator fixed the cause)
    again = open_resume(run).trainer
    assert again.failed_in_a_row == 0
    # one more failure after the stop, killed: the next resume is at one, not anew
    _failing(again, [True])
    again.run(max_records=1)
    assert open_resume(run).trainer.failed_in_a_row == 1


def test_the_operators_no_is_logged_but_not_counted(tmp_path: Path) -> None:
    """Declined motions (OperatorDeclinedError) are failed records flagged declined; they never stop the run."""
    from bagbot.real_world import OperatorDeclinedError

    trainer = Trainer(_config(limit=1), tmp_path / "run")
    trainer.open_run_dir(fresh=True)
    real, calls = trainer.world.execute, [0]

    def execute(plan):
        calls[0] += 1
        if calls[0] <= 3:
            raise OperatorDeclinedError("motion")
        return real(plan)

    trainer.world.execute = execute
    trainer.run()
    records = read_log(tmp_path / "run" / LOG_NAME).records
    declined = [r for r in records if r.get("declined")]
    assert len(declined) == 3 and all(r["status"] == "failed" for r in declined)
    assert trainer.finished()


def test_failures_in_a_row_reads_the_logs_end() -> None:
    """Trailing failed records count; unreadable set-ups and declines are skipped; anything else ends the row."""
    rows = [
        {"status": "failed"},
        {"status": "executed"},
        {"status": "failed"},
        {"status": "unobservable"},
        {"status": "failed", "declined": True},
        {"status": "failed"},
    ]
    assert failures_in_a_row(rows) == 2
    assert failures_in_a_row(rows[:2]) == 0
    assert failures_in_a_row([]) == 0


def _first_set_up_diverges(trainer: Trainer) -> list[int]:
    """Make the world's first reset raise PhysicsDivergedError (then reset as before); return the call count."""
    from bagbot.physics.errors import PhysicsDivergedError

    real, calls = trainer.world.reset, [0]

    def reset(seed=None, start_step=1):
        calls[0] += 1
        if calls[0] == 1:
            raise PhysicsDivergedError("a bad velocity", 33, "bag_5", 0.4, 0.002)
        return real(seed=seed, start_step=start_step)

    trainer.world.reset = reset
    return calls


@pytest.mark.parametrize("schedule", ["per-state", "episodes"])
def test_a_diverged_set_up_is_a_failed_try_and_the_next_one_is_taken(
    tmp_path: Path, caplog: pytest.LogCaptureFixture, schedule: str
) -> None:
    """Either schedule: a set-up raising PhysicsDivergedError is logged and made again; an unmarked error is raised at once."""
    config = _config().replace(train={"schedule": schedule})
    trainer = Trainer(config, tmp_path / "run")
    trainer.open_run_dir(fresh=True)
    calls = _first_set_up_diverges(trainer)
    trainer.loop.prepare()
    with caplog.at_level("WARNING", logger="bagbot.run_parts"):
        record = trainer.step()
    assert calls[0] == 2 and record["status"] != "failed"
    if schedule == "per-state":
        assert record["setup_tries"] == 2
    assert any("set-up 1 of step 1 failed" in r.message for r in caplog.records)

    def broken(seed=None, start_step=1):
        raise ConfigError("[sim]", "broken", "sim.bag")

    trainer.world.reset = broken
    trainer.position.in_episode = False  # the episodes schedule: a new episode
    with pytest.raises(ConfigError):
        trainer.step()


def test_an_experiment_row_that_stops_names_itself_and_is_left_out(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """In `bagbot experiment`, a run whose executions keep failing is returned stopped, named by learner, N and seed."""
    from bagbot import experiments

    _lose_every_execution(monkeypatch)
    base = _config().to_dict()
    out = experiments._train_eval((base, "pi-learning", 1, 4, ()))
    row = "experiment row pi-learning, 1 steps per state, seed 4"
    assert out["stopped"].startswith(row + ": training stopped: 3 executions")
    assert "(train.max_failed_in_a_row = 3)" in out["stopped"]
    assert "eval" not in out and out["seed"] == 4


def test_a_stopped_run_is_left_out_of_the_tables_and_the_rest_are_kept() -> None:
    """aggregate: a row's stopped seed is counted apart; its other seeds make the row's means."""
    from bagbot.experiments import Row, aggregate

    per_state = {s: {"mean_reward": 0.5} for s in ("s0", "s1", "s2", "s3")}
    kept = {
        "learner": "pi-learning",
        "steps_per_state": 1,
        "seed": 0,
        "train": {"per_state": per_state, "steps": 4, "robot_time_s": 60.0},
        "eval": {
            "per_step": {str(k): 1 for k in (1, 2, 3, 4)},
            "from_step": {"1": 1, "2": 0},
        },
        "curve": [],
        "bags": {},
    }
    stopped = {
        "learner": "pi-learning",
        "steps_per_state": 1,
        "seed": 1,
        "stopped": "experiment row pi-learning, 1 steps per state, seed 1: ...",
        "bags": {},
    }
    table = aggregate([kept, stopped], [Row("pi-learning", 1)])["rows"]
    (entry,) = table.values()
    assert entry["seeds"] == 1 and entry["stopped_seeds"] == 1
    assert entry["success_from_step"] == [1, 0]
    assert aggregate([stopped], [Row("pi-learning", 1)])["rows"] == {}


def test_the_experiment_cli_writes_its_tables_and_names_the_stopped_run(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    """`bagbot experiment paper` with a run that stops: its outputs are written, one line names the run, exit 2."""
    import json

    _lose_every_execution(monkeypatch)
    cfg = tmp_path / "run.toml"
    cfg.write_text('[sim]\nobserver = "oracle"\n')
    out = tmp_path / "out"
    argv = ["experiment", "paper", "--config", str(cfg), "--seeds", "1"]
    argv += ["--budgets", "1", "--learners", "pi-learning", "--bags", ""]
    code = main([*argv, "--out", str(out)])
    captured = capsys.readouterr()
    assert code == 2
    err = [line for line in captured.err.splitlines() if line.startswith("bagbot:")]
    assert (
        len(err) == 1
        and "experiment row pi-learning, 1 steps per state, seed 0" in err[0]
    )
    assert "on the sim world" in captured.out
    summary = json.loads((out / "summary.json").read_text())
    assert summary["stopped"] and summary["rows"] == {}


def test_the_demo_names_its_stopped_runs_and_exits_2(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    """`bagbot demo` whose runs all stop: its outputs are written, a line names each stopped run, exit 2."""
    import json

    _lose_every_execution(monkeypatch)
    out = tmp_path / "out"
    code = main(["demo", "--budgets", "1", "--out", str(out)])
    captured = capsys.readouterr()
    assert code == 2
    err = [line for line in captured.err.splitlines() if line.startswith("bagbot:")]
    summary = json.loads((out / "summary.json").read_text())
    assert summary["stopped"] and len(err) == len(summary["stopped"])
    assert "experiment row pi-learning, 1 steps per state, seed 0" in err[0]
    assert all("not in the tables" in line for line in err)
    # --json says the same, with the same exit code
    code = main(["demo", "--budgets", "1", "--out", str(tmp_path / "j"), "--json"])
    document = json.loads(capsys.readouterr().out)
    assert code == 2 and document["stopped"] == summary["stopped"]


def test_a_failed_execution_logs_what_the_world_recorded_of_it_never_the_last_steps(
    tmp_path: Path,
) -> None:
    """A world that records an outcome before it raises (the physics' contacts) has it logged; a stale one from the step before is not."""
    from bagbot.sim.world import Outcome

    trainer = Trainer(_config(limit=5), tmp_path / "run")
    trainer.open_run_dir(fresh=True)
    trainer.loop.prepare()
    world = trainer.world
    real = world.execute
    calls = [0]

    class Partial:
        def to_dict(self) -> dict:
            return {"message": "diverged", "table_contacts": [{"kind": "arm"}]}

    def execute(plan):
        calls[0] += 1
        if calls[0] == 1:
            return real(plan)  # leaves its outcome behind
        if calls[0] == 2:
            raise DriverConnectionError("127.0.0.1:30200", "connection lost")
        world.last_outcome = Partial()
        raise DriverConnectionError("127.0.0.1:30200", "lost mid-plan")

    world.execute = execute
    try:
        records = [trainer.step() for _ in range(3)]
    finally:
        trainer.close()
    assert records[0]["status"] == "executed"
    assert isinstance(world.last_outcome, Partial | Outcome)
    assert records[1]["status"] == "failed" and records[1].get("outcome") is None
    assert records[2]["status"] == "failed"
    assert records[2]["outcome"]["table_contacts"] == [{"kind": "arm"}]
    logged = read_log(tmp_path / "run" / LOG_NAME).records
    assert logged[2]["outcome"]["message"] == "diverged"
