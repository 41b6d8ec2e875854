"""Bandits: UCB1 and Thompson find the best arm of an 81-arm Gaussian problem; unit checks."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy import stats

from learners.eps_greedy import EpsGreedyBandit
from learners.thompson import (
    ThompsonBandit,
    normal_gamma_update,
    posterior_mean_draws,
)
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


@settings(max_examples=60, deadline=None)
@given(
    rewards=st.lists(st.floats(-0.1, 1.0), min_size=1, max_size=30),
    m0=st.floats(-1.0, 1.0),
    k0=st.floats(0.1, 5.0),
    a0=st.floats(0.1, 5.0),
    b0=st.floats(0.01, 2.0),
)
def test_sequential_normal_gamma_equals_the_batch_posterior(rewards, m0, k0, a0, b0):
    """Updating one reward at a time gives the textbook batch Normal-Gamma posterior."""
    post = (m0, k0, a0, b0)
    for x in rewards:
        post = normal_gamma_update(*post, x)
    x = np.array(rewards)
    n, mean = len(x), float(x.mean())
    expected = (
        (k0 * m0 + n * mean) / (k0 + n),
        k0 + n,
        a0 + n / 2,
        b0
        + 0.5 * float(((x - mean) ** 2).sum())
        + k0 * n * (mean - m0) ** 2 / (2 * (k0 + n)),
    )
    assert post == pytest.approx(expected, rel=1e-9, abs=1e-12)


def test_posterior_draws_follow_the_normal_gamma_marginal():
    """Thompson's Student-t draws match mu drawn hierarchically (lambda ~ Gamma, mu | lambda ~ Normal)."""
    m, k, a, b = 0.3, 4.0, 2.5, 0.2
    rng = np.random.default_rng(0)
    n = 20_000
    ones = np.ones(n)
    draws = posterior_mean_draws(m * ones, k * ones, a * ones, b * ones, rng)
    precision = rng.gamma(shape=a, scale=1.0 / b, size=n)
    hierarchical = rng.normal(m, 1.0 / np.sqrt(k * precision))
    assert stats.ks_2samp(draws, hierarchical).pvalue > 0.01
    # Variance of a t with nu = 2a: scale^2 nu / (nu - 2), scale^2 = b / (a k).
    assert np.var(draws) == pytest.approx(b / (a * k) * (2 * a) / (2 * a - 2), rel=0.1)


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
