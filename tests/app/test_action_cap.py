"""A learner that caps the actions per state is refused before a run starts, not at its first frame."""

from __future__ import annotations

import importlib.util
import json
import sys
from pathlib import Path

import pytest

from bagbot import training
from bagbot.action_cap import SIZE_KEYS, check_action_cap
from bagbot.cli.main import main
from bagbot.config import RunConfig
from plugins.errors import ConfigError
from plugins.states import ACTIVE_STATES

#: (state, one [perception] change that takes its space past 81 actions, its size).
TOO_BIG = [
    ("s0", {"zeta": 4}, "16 x 9 = 144"),
    ("s0", {"lift_heights_m": [0.1 + 0.02 * k for k in range(10)]}, "9 x 10 = 90"),
    ("s1", {"edge_points": 10}, "10 x 9 = 90"),
    ("s1", {"drag_depth_fracs": [0.1, 0.2, 0.3, 0.4]}, "9 x 12 = 108"),
    ("s1", {"drag_lateral_fracs": [-0.2, -0.1, 0.0, 0.1]}, "9 x 12 = 108"),
    ("s2", {"place_grid": 10}, "1 x 100 = 100"),
    ("s3", {"s3_grid": 10}, "100 x 1 = 100"),
]


def baselines_missing() -> bool:
    from learners.baselines import unavailable

    return unavailable() is not None


@pytest.mark.parametrize(("label", "change", "size"), TOO_BIG)
def test_each_state_too_big_for_the_cap_names_the_key_that_grew(
    label: str, change: dict, size: str
) -> None:
    """A grid or list past the cap: ConfigError naming the state, its size, the cap and the changed key."""
    config = RunConfig.from_mapping({"perception": change})
    with pytest.raises(ConfigError) as err:
        check_action_cap(config, "perception", 81, "the learner 'dqn'")
    state = next(s for s in ACTIVE_STATES if s.label == label)
    (key,) = change
    assert err.value.key == f"perception.{key}"
    assert key in SIZE_KEYS[state]
    assert f"{label} would have {size} actions" in err.value.reason
    assert "at most 81" in err.value.reason
    verb = "shorten" if isinstance(change[key], list) else "lower"
    assert f"{verb} perception.{key}" in err.value.reason


def test_the_defaults_fit_and_no_cap_or_the_oracle_takes_any() -> None:
    """The default grids fit 81; no cap, or spaces the oracle builds, are never refused."""
    check_action_cap(RunConfig(), "perception", 81, "x")
    big = RunConfig.from_mapping({"perception": {"zeta": 12}})
    check_action_cap(big, "perception", None, "x")
    check_action_cap(big, "oracle", 81, "x")
    with pytest.raises(ConfigError):
        check_action_cap(RunConfig(), "perception", 80, "x")


@pytest.mark.skipif(
    baselines_missing(), reason="the deep baselines need the [baselines] extra"
)
@pytest.mark.parametrize("command", ["train", "evaluate", "experiment"])
def test_a_deep_baseline_on_a_grid_past_81_is_refused_before_it_runs(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], command: str
) -> None:
    """Train, evaluate or an experiment with dqn and zeta = 4: one line naming it, exit 2, nothing written."""
    path = tmp_path / "run.toml"
    path.write_text('[perception]\nzeta = 4\n[sim]\nobserver = "perception"\n')
    run = tmp_path / "r"
    if command == "evaluate":  # a run trained with a small grid, then its config grown
        ok = ["--steps-per-state", "1", "--planning", "skip", "--learner", "dqn"]
        assert main(["train", "--run-dir", str(run), *ok]) == 0
        cfg = run / "config.toml"
        text = cfg.read_text()
        assert "\nzeta = 3\n" in text
        cfg.write_text(text.replace("\nzeta = 3\n", "\nzeta = 4\n"))
        # a run from before meta.json kept its config: the edit itself is not caught
        meta = json.loads((run / "meta.json").read_text())
        del meta["config_sha256"], meta["config"]
        (run / "meta.json").write_text(json.dumps(meta))
        capsys.readouterr()
        code = main(["evaluate", str(run), "--attempts", "1"])
    elif command == "experiment":  # the refusal comes before pi-learning's row runs
        argv = ["experiment", "paper", "--config", str(path), "--seeds", "1"]
        argv += ["--budgets", "1", "--learners", "pi-learning,dqn", "--out", str(run)]
        code = main(argv)
    else:
        code = main(
            ["train", "--config", str(path), "--learner", "dqn", "--run-dir", str(run)]
        )
    err = capsys.readouterr().err
    assert code == 2, err
    assert "perception.zeta" in err and "16 x 9 = 144" in err and "'dqn'" in err
    assert len(err.strip().splitlines()) == 1 and "Traceback" not in err
    if command != "evaluate":
        assert not run.exists()


@pytest.mark.skipif(
    importlib.util.find_spec("gymnasium") is None, reason="needs gymnasium"
)
def test_the_gym_environment_refuses_a_grid_past_its_discrete_81() -> None:
    """BaggingEnv on zeta = 4 raises at construction, naming Discrete(81)."""
    from bagbot.gym_env import BaggingEnv

    config = RunConfig.from_mapping(
        {"perception": {"zeta": 4}, "sim": {"observer": "perception"}}
    )
    with pytest.raises(ConfigError, match=r"Discrete\(81\)"):
        BaggingEnv(config)


class Refuser:
    """A learner that takes at most 10 actions a state (the oracle's defaults are 81)."""

    name = "refuser"
    max_actions = 10


def test_no_world_is_built_when_the_observer_perceives(monkeypatch) -> None:
    """[sim] observer = "perception": refused before make_world (a real cell would connect)."""
    monkeypatch.setattr(training, "make_learner", lambda config, plugins: Refuser())

    def no_world(*args: object, **kwargs: object) -> None:
        raise AssertionError("a world was built before the refusal")

    monkeypatch.setattr(training, "make_world", no_world)
    config = RunConfig.from_mapping({"sim": {"observer": "perception"}})
    with pytest.raises(ConfigError, match="at most 10"):
        training.Trainer(config)


def test_a_world_that_perceives_under_the_oracle_setting_is_closed_on_refusal(
    monkeypatch,
) -> None:
    """[sim] observer = "oracle" on a world without ground truth: refused after building it, and it is closed."""
    sys.path.insert(0, str(Path(__file__).parent))
    from cell_world import CellWorld

    closed: list[bool] = []

    class ClosingWorld(CellWorld):
        def close(self) -> None:
            closed.append(True)

    def world(*args: object, **kwargs: object) -> CellWorld:
        return ClosingWorld(0.0)

    monkeypatch.setattr(training, "make_learner", lambda config, plugins: Refuser())
    monkeypatch.setattr(training, "make_world", world)
    config = RunConfig.from_mapping({"sim": {"observer": "oracle"}})
    with pytest.raises(ConfigError, match="at most 10"):
        training.Trainer(config)
    assert closed == [True]
