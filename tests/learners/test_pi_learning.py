"""Pi-learning: the three Eq. 5 update rules, the epsilon schedule, Eq. 7 and its checks."""

import math

import pytest

from learners.errors import SpaceSizeError
from learners.exploration import scheduled_epsilon
from learners.pi_learning import PiLearner, PiLearningSettings
from plugins import ActionSpace, InvalidValueError, TaskState

S0, S1 = TaskState.FOLDED, TaskState.EXPANDED
SPACE0 = ActionSpace.default(S0)
SPACE1 = ActionSpace.default(S1)

# (action, reward) in s0; action 3 is chosen once in between to show that m
# counts visits of each (s, a) pair separately.
SEQUENCE = [(5, 0.5), (5, 1.0), (3, -0.1), (5, 0.2), (5, 0.8)]

# Hand-computed Pi(s0, 5) after each of its four visits (m = 1, 2, 3, 4):
#   mean:  0.5;  0.5 + (1.0 - 0.5)/2 = 0.75;  0.75 + (0.2 - 0.75)/3 = 17/30;
#          17/30 + (0.8 - 17/30)/4 = 0.625 (= the mean of 0.5, 1, 0.2, 0.8)
#   paper: (0 + 0.5)/1 = 0.5;  (0.5 + 1.0)/2 = 0.75;  (0.75 + 0.2)/3 = 19/60;
#          (19/60 + 0.8)/4 = 67/240
#   last:  0.5, 1.0, 0.2, 0.8
EXPECTED_PI5 = {
    "mean": [0.5, 0.75, 17 / 30, 0.625],
    "paper": [0.5, 0.75, 19 / 60, 67 / 240],
    "last": [0.5, 1.0, 0.2, 0.8],
}


@pytest.mark.parametrize("rule", ["mean", "paper", "last"])
def test_update_rules_hand_computed(rule):
    """Each update rule gives the hand-computed values on a fixed reward sequence."""
    learner = PiLearner(seed=0, update_rule=rule)
    seen = []
    for action, reward in SEQUENCE:
        learner.update(S0, SPACE0, action, reward, S0, SPACE0)
        if action == 5:
            seen.append(float(learner.table(S0, "pi")[5]))
    assert seen == pytest.approx(EXPECTED_PI5[rule], abs=1e-12)
    pi = learner.table(S0, "pi")
    assert pi[3] == pytest.approx(-0.1)  # one visit: every rule gives R
    assert learner.table(S0, "visits")[5] == 4
    assert learner.table(S0, "visits")[3] == 1
    assert sum(pi != 0) == 2  # untouched actions stay at 0 (Algorithm 1, line 1)


def test_paper_rule_shrinks_with_constant_reward():
    """Eq. 5 as printed is no mean: with R = 1 each time it falls towards 1/(m-1)."""
    learner = PiLearner(seed=0, update_rule="paper")
    values = []
    for _ in range(6):
        learner.update(S0, SPACE0, 0, 1.0, S0, SPACE0)
        values.append(float(learner.table(S0, "pi")[0]))
    # 1, (1+1)/2, (1+1)/3, (2/3+1)/4, (5/12+1)/5, (17/60+1)/6
    assert values == pytest.approx([1, 1, 2 / 3, 5 / 12, 17 / 60, 77 / 360])


@pytest.mark.parametrize(
    ("steps_done", "expected"), [(0, 1.0), (5, 0.525), (10, 0.05), (20, 0.05)]
)
def test_epsilon_schedule_values(steps_done, expected):
    """The schedule 0.05 + 0.95 max(0, 1 - n_s/N) at n_s = 0, N/2, N and 2N (N = 10)."""
    assert scheduled_epsilon(steps_done, 10) == pytest.approx(expected)
    learner = PiLearner(seed=1, steps_per_state=10)
    for _ in range(steps_done):
        learner.update(S0, SPACE0, 0, 0.1, S0, SPACE0)
    assert learner.epsilon(S0) == pytest.approx(expected)
    assert learner.epsilon(S1) == pytest.approx(1.0)  # per state: s1 is untouched


def test_selects_uniformly_at_first_then_greedy():
    """Schedule at n_s = 0 explores the whole space; a constant 0 is greedy only."""
    learner = PiLearner(seed=2, steps_per_state=10_000)
    picks = {learner.select(S0, SPACE0) for _ in range(2000)}
    assert picks == set(range(SPACE0.size))
    greedy_only = PiLearner(seed=2, epsilon=0.0)
    greedy_only.update(S0, SPACE0, 42, 0.9, S0, SPACE0)
    assert {greedy_only.select(S0, SPACE0) for _ in range(200)} == {42}
    assert greedy_only.greedy(S0, SPACE0) == 42


def test_greedy_ties_broken_by_seeded_generator():
    """All-zero table: the tie-break is random, but the same seed gives the same picks."""
    a, b = PiLearner(seed=7), PiLearner(seed=7)
    picks_a = [a.greedy(S0, SPACE0) for _ in range(30)]
    picks_b = [b.greedy(S0, SPACE0) for _ in range(30)]
    assert picks_a == picks_b
    assert len(set(picks_a)) > 5


def test_tables_created_lazily_and_size_is_fixed():
    """A state's table appears on first sight; a differently sized space is an error."""
    learner = PiLearner(seed=0)
    assert learner.table(S1, "pi") is None
    learner.select(S1, ActionSpace(S1, 3, 2))
    assert learner.table(S1, "pi").shape == (6,)
    with pytest.raises(SpaceSizeError) as info:
        learner.select(S1, SPACE1)
    assert (info.value.expected_size, info.value.size) == (6, 81)
    with pytest.raises(SpaceSizeError):
        learner.update(S0, SPACE0, 0, 0.5, S1, SPACE1)


def test_space_of_another_state_rejected():
    """The space passed must be the space of the state passed."""
    learner = PiLearner(seed=0)
    with pytest.raises(InvalidValueError, match="space"):
        learner.select(S0, SPACE1)


def test_next_space_and_terminality():
    """A terminal next state takes no space; a non-terminal one may come without one."""
    learner = PiLearner(seed=0)
    with pytest.raises(InvalidValueError, match="next_space"):
        learner.update(S0, SPACE0, 0, 0.5, TaskState.FAILURE, SPACE1)
    with pytest.raises(InvalidValueError, match="action space of s1"):
        learner.update(S0, SPACE0, 0, 0.5, S1, SPACE0)  # the space of another state
    learner.update(S0, SPACE0, 0, 0.5, TaskState.FAILURE, None)
    learner.update(S0, SPACE0, 0, 0.5, S1, None)  # e.g. no pose points in the frame
    assert learner.table(S0, "visits")[0] == 2


@pytest.mark.parametrize(
    ("name", "value"),
    [
        ("steps_per_state", 0),
        ("steps_per_state", -3),
        ("steps_per_state", 2.5),
        ("steps_per_state", True),
        ("epsilon", -0.01),
        ("epsilon", 1.5),
        ("epsilon", math.nan),
        ("epsilon", "sometimes"),
        ("update_rule", "median"),
        ("seed", -1),
    ],
)
def test_bad_settings_name_the_value(name, value):
    """Each bad hyperparameter raises InvalidValueError carrying the value."""
    with pytest.raises(InvalidValueError) as info:
        PiLearner(**{name: value})
    assert info.value.value is value or info.value.value == value
    assert repr(value) in str(info.value)


def test_unknown_setting_rejected():
    """A keyword that is no setting is rejected, listing the accepted ones."""
    with pytest.raises(InvalidValueError, match="update_rule"):
        PiLearner(learning_rate=0.1)


def test_settings_from_toml(tmp_path):
    """Settings load from a TOML table; unknown keys are a ConfigError."""
    from plugins import ConfigError

    path = tmp_path / "learner.toml"
    path.write_text('[learner]\nupdate_rule = "last"\nsteps_per_state = 50\nseed = 3\n')
    settings = PiLearningSettings.from_toml(path, table="learner")
    assert settings == PiLearningSettings(
        update_rule="last", steps_per_state=50, seed=3
    )
    assert PiLearner(settings).hyperparameters["update_rule"] == "last"
    path.write_text("[learner]\nupdaterule = 'last'\n")
    with pytest.raises(ConfigError, match="updaterule"):
        PiLearningSettings.from_toml(path, table="learner")
