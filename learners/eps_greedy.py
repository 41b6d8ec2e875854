"""Epsilon-greedy bandit per state: sample-mean estimates, explore with probability epsilon.

Each active state is its own multi-armed bandit over its action indices; the
estimate of an arm is the mean of its rewards, mean <- mean + (R - mean) / n.
The next state is ignored. Epsilon is a constant (default 0.1) or the same
per-state schedule as Pi-learning.
"""

from __future__ import annotations

import dataclasses

from learners.base import EpsilonGreedyLearner, Tables, Transition, update_sample_mean
from learners.exploration import EpsilonSettings


@dataclasses.dataclass(frozen=True)
class EpsGreedySettings(EpsilonSettings):
    """Settings of the epsilon-greedy bandit.

    Attributes:
        epsilon: A constant in [0, 1] (default 0.1) or "schedule".
        steps_per_state: N of the schedule (unused with a constant epsilon).
    """

    epsilon: float | str = 0.1


class EpsGreedyBandit(EpsilonGreedyLearner):
    """Epsilon-greedy: tables ``mean`` and ``pulls`` per state."""

    name = "eps-greedy"
    settings_class = EpsGreedySettings
    table_fields = (("mean", "float", 0.0), ("pulls", "int", 0))
    value_field = "mean"
    settings: EpsGreedySettings

    def _update(self, tables: Tables, step: Transition) -> None:
        update_sample_mean(tables["mean"], tables["pulls"], step.action, step.reward)
