"""A learner that caps the actions per state is refused before a run starts, not at its first frame."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import pytest

from bagbot.cli.main import main
from bagbot.config import RunConfig
from bagbot.run_parts import SIZE_KEYS, check_action_cap
from plugins.errors import ConfigError
from plugins.states import ACTIVE_STATES

#: One [perception] change per state that takes its space past 81 actions.
TOO_BIG = {
    "s0": {"zeta": 4},
    "s1": {"edge_points": 10},
    "s2": {"place_grid": 10},
    "s3": {"s3_grid": 10},
}


@pytest.mark.parametrize("label", sorted(TOO_BIG))
def test_each_state_too_big_for_the_cap_is_named_by_its_key(label: str) -> None:
    """A grid past the cap: ConfigError naming the state, its size, the cap and its key."""
    config = RunConfig.from_mapping({"perception": TOO_BIG[label]})
    with pytest.raises(ConfigError) as err:
        check_action_cap(config, "perception", 81, "the learner 'dqn'")
    state = next(s for s in ACTIVE_STATES if s.label == label)
    assert err.value.key == SIZE_KEYS[state][0]
    assert err.value.key.removeprefix("perception.") in TOO_BIG[label]
    assert f"{label} would have" in err.value.reason
    assert "at most 81" in err.value.reason


def test_the_defaults_fit_and_no_cap_or_the_oracle_takes_any() -> None:
    """The default grids fit 81; no cap, or spaces the oracle builds, are never refused."""
    check_action_cap(RunConfig(), "perception", 81, "x")
    big = RunConfig.from_mapping({"perception": {"zeta": 12}})
    check_action_cap(big, "perception", None, "x")
    check_action_cap(big, "oracle", 81, "x")
    with pytest.raises(ConfigError):
        check_action_cap(RunConfig(), "perception", 80, "x")


@pytest.mark.skipif(
    importlib.util.find_spec("stable_baselines3") is None,
    reason="the deep baselines need the [baselines] extra",
)
@pytest.mark.parametrize("command", ["train", "evaluate"])
def test_a_deep_baseline_on_a_grid_past_81_is_refused_before_a_run_directory(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], command: str
) -> None:
    """`bagbot train --learner dqn` with zeta = 4: one line, exit 2, no run directory."""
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
        capsys.readouterr()
        code = main(["evaluate", str(run), "--attempts", "1"])
    else:
        code = main(
            ["train", "--config", str(path), "--learner", "dqn", "--run-dir", str(run)]
        )
    err = capsys.readouterr().err
    assert code == 2, err
    assert "perception.zeta" in err and "16 x 9 = 144" in err and "'dqn'" in err
    assert len(err.strip().splitlines()) == 1 and "Traceback" not in err
    if command == "train":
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
