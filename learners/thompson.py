"""Thompson sampling per state, Gaussian rewards with unknown mean and variance.

Each arm's rewards are modelled as Normal(mu, 1/lambda) with a Normal-Gamma
prior on (mu, lambda): mu | lambda ~ Normal(m0, 1/(kappa0 * lambda)),
lambda ~ Gamma(shape alpha0, rate beta0). After a reward x the posterior stays
Normal-Gamma (conjugacy):

    kappa' = kappa + 1
    m'     = (kappa * m + x) / kappa'
    alpha' = alpha + 1/2
    beta'  = beta + kappa * (x - m)^2 / (2 * kappa')

Integrating lambda out, mu's marginal is a Student-t with 2 alpha degrees of
freedom, location m and scale sqrt(beta / (alpha * kappa)); ``select`` draws
one sample per arm from it and takes the largest. ``greedy`` takes the largest
posterior mean m.

Default prior, for rewards in [-0.1, 1] (Eq. 6): m0 = 0.45, the middle of the
range, worth kappa0 = 1 observation; alpha0 = 1 and beta0 = 0.075, a prior
guess of the reward noise of sqrt(beta0 / alpha0) ~ 0.27 (a quarter of the
range) worth 2 alpha0 = 2 observations. Untried arms thus sample from a t
with 2 degrees of freedom around 0.45 with scale 0.27: wide enough to cover
the whole range, so every arm gets a chance, while a few real rewards
dominate it quickly.
"""

from __future__ import annotations

import dataclasses
import math
import numbers
from typing import Any

import numpy as np

from learners.base import TabularLearner
from learners.exploration import argmax_random_tie
from learners.settings import LearnerSettings
from plugins.errors import InvalidValueError
from plugins.states import TaskState


def _check(name: str, value: Any, positive: bool) -> float:
    ok = (
        isinstance(value, numbers.Real)
        and not isinstance(value, bool)
        and math.isfinite(float(value))
        and (value > 0 or not positive)
    )
    if not ok:
        raise InvalidValueError(
            name, value, "a finite number > 0" if positive else "a finite number"
        )
    return float(value)


@dataclasses.dataclass(frozen=True)
class ThompsonSettings(LearnerSettings):
    """The Normal-Gamma prior of every arm.

    Attributes:
        prior_mean: m0, the prior guess of an arm's mean reward.
        prior_strength: kappa0 > 0, how many observations m0 is worth.
        prior_shape: alpha0 > 0, the Gamma shape of the precision prior.
        prior_rate: beta0 > 0, the Gamma rate of the precision prior.
    """

    prior_mean: float = 0.45
    prior_strength: float = 1.0
    prior_shape: float = 1.0
    prior_rate: float = 0.075

    def validate(self) -> None:
        """All finite; the last three positive."""
        self._set("prior_mean", _check("prior_mean", self.prior_mean, False))
        for name in ("prior_strength", "prior_shape", "prior_rate"):
            self._set(name, _check(name, getattr(self, name), True))


def normal_gamma_update(
    mean: float, strength: float, shape: float, rate: float, reward: float
) -> tuple[float, float, float, float]:
    """The Normal-Gamma posterior (m, kappa, alpha, beta) after one reward."""
    new_strength = strength + 1.0
    new_mean = (strength * mean + reward) / new_strength
    new_rate = rate + strength * (reward - mean) ** 2 / (2.0 * new_strength)
    return new_mean, new_strength, shape + 0.5, new_rate


class ThompsonBandit(TabularLearner):
    """Thompson sampling: posterior tables ``mean``, ``strength``, ``shape``, ``rate``."""

    name = "thompson"
    settings_class = ThompsonSettings
    settings: ThompsonSettings

    def __init__(self, settings: ThompsonSettings | None = None, **overrides: Any):
        super().__init__(settings, **overrides)
        s = self.settings
        # Per-instance fields: the initial values are the prior.
        self.table_fields = (
            ("mean", "float", s.prior_mean),
            ("strength", "float", s.prior_strength),
            ("shape", "float", s.prior_shape),
            ("rate", "float", s.prior_rate),
            ("pulls", "int", 0),
        )

    def _select(self, state: TaskState, tables: dict[str, np.ndarray]) -> int:
        # One draw of each arm's mean from its Student-t marginal.
        scale = np.sqrt(tables["rate"] / (tables["shape"] * tables["strength"]))
        draws = tables["mean"] + scale * self._rng.standard_t(2.0 * tables["shape"])
        return argmax_random_tie(draws, self._rng)

    def _greedy(self, state: TaskState, tables: dict[str, np.ndarray]) -> int:
        return argmax_random_tie(tables["mean"], self._rng)

    def _update(
        self,
        state: TaskState,
        tables: dict[str, np.ndarray],
        action: int,
        reward: float,
        next_state: TaskState,
        next_tables: dict[str, np.ndarray] | None,
    ) -> None:
        posterior = normal_gamma_update(
            float(tables["mean"][action]),
            float(tables["strength"][action]),
            float(tables["shape"][action]),
            float(tables["rate"][action]),
            reward,
        )
        for field, value in zip(
            ("mean", "strength", "shape", "rate"), posterior, strict=True
        ):
            tables[field][action] = value
        tables["pulls"][action] += 1
