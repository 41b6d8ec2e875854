"""Bandits: UCB1 and Thompson find the best arm of an 81-arm Gaussian problem; unit checks."""

import math

import numpy as np
import pytest

from learners.eps_greedy import EpsGreedyBandit
from learners.thompson import ThompsonBandit, normal_gamma_update
from learners.ucb1 import Ucb1Bandit, ucb1_scores
from plugins import ActionSpace, InvalidValueError, TaskState

S3 = TaskState.OBJECT_IN_OPENING
SPACE = ActionSpace(S3, 81, 1)

# The 81-arm problem: means uniform in [0, 0.6], arm 37 raised to 0.85;
# rewards are Gaussian (sd 0.15) clipped to the task's range [-0.1, 1].
ARM_MEANS = np.random.default_rng(81).uniform(0.0, 0.6, 81)
BEST_ARM = 37
ARM_MEANS[BEST_ARM] = 0.85
STEPS = 3000


def _play(learner, seed):
    env = np.random.default_rng(seed)
    for _ in range(STEPS):
        arm = learner.select(S3, SPACE)
        reward = float(np.clip(ARM_MEANS[arm] + env.normal(0.0, 0.15), -0.1, 1.0))
        learner.update(S3, SPACE, arm, reward, S3, SPACE)
    return learner


@pytest.mark.parametrize("cls", [Ucb1Bandit, ThompsonBandit])
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_finds_best_of_81_arms(cls, seed):
    """After 3000 pulls the greedy arm and the most-pulled arm are the best arm."""
    learner = _play(cls(seed=seed), seed + 100)
    assert learner.greedy(S3, SPACE) == BEST_ARM
    assert int(np.argmax(learner.table(S3, "pulls"))) == BEST_ARM


def test_ucb1_tries_every_arm_first():
    """UCB1's first 81 pulls are each arm once."""
    learner = Ucb1Bandit(seed=5)
    first = []
    for _ in range(81):
        arm = learner.select(S3, SPACE)
        first.append(arm)
        learner.update(S3, SPACE, arm, 0.0, S3, SPACE)
    assert sorted(first) == list(range(81))
    assert first != list(range(81))  # the order comes from the seeded generator


def test_ucb1_scores_hand_computed():
    """UCB1 scores mean + sqrt(2 ln n / n_a) with means (0.5, 0.2), pulls (2, 1), n = 3."""
    scores = ucb1_scores(np.array([0.5, 0.2]), np.array([2, 1]), 1.0)
    # sqrt(2 ln 3 / 2) = 1.0481470, sqrt(2 ln 3) = 1.4823038
    assert scores == pytest.approx([1.5481470, 1.6823038], abs=1e-6)


def test_normal_gamma_update_hand_computed():
    """Prior (0.45, 1, 1, 0.075) and reward 0.85 give (0.65, 2, 1.5, 0.115)."""
    # m' = (0.45 + 0.85)/2, beta' = 0.075 + 1 * 0.4^2 / (2 * 2)
    assert normal_gamma_update(0.45, 1.0, 1.0, 0.075, 0.85) == pytest.approx(
        (0.65, 2.0, 1.5, 0.115)
    )
    learner = ThompsonBandit(seed=0)
    learner.update(S3, SPACE, 3, 0.85, TaskState.SUCCESS, None)
    assert learner.table(S3, "mean")[3] == pytest.approx(0.65)
    assert learner.table(S3, "rate")[3] == pytest.approx(0.115)
    assert learner.table(S3, "mean")[4] == pytest.approx(0.45)  # still the prior


def test_eps_greedy_sample_mean():
    """The eps-greedy estimate is the sample mean of an arm's rewards."""
    learner = EpsGreedyBandit(seed=0)
    for reward in (0.2, 0.4, 0.9):
        learner.update(S3, SPACE, 10, reward, S3, SPACE)
    assert learner.table(S3, "mean")[10] == pytest.approx(0.5)
    assert learner.greedy(S3, SPACE) == 10


@pytest.mark.parametrize(
    ("cls", "name", "value"),
    [
        (Ucb1Bandit, "exploration", -1.0),
        (Ucb1Bandit, "exploration", math.nan),
        (ThompsonBandit, "prior_strength", 0.0),
        (ThompsonBandit, "prior_rate", -0.5),
        (ThompsonBandit, "prior_mean", math.inf),
        (EpsGreedyBandit, "epsilon", 1.2),
    ],
)
def test_bad_bandit_settings(cls, name, value):
    """Bandit hyperparameters are validated and the error names the value."""
    with pytest.raises(InvalidValueError) as info:
        cls(**{name: value})
    assert info.value.name == name
