"""Epsilon-greedy bandit per state: sample-mean estimates, explore with probability epsilon.

Each active state is its own multi-armed bandit over its action indices; the
estimate of an arm is the mean of its rewards, mean <- mean + (R - mean) / n.
The next state is ignored. Epsilon is a constant (default 0.1) or the same
per-state schedule as Pi-learning.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from learners.base import TabularLearner
from learners.exploration import (
    argmax_random_tie,
    current_epsilon,
    epsilon_greedy,
    validate_epsilon,
    validate_steps_per_state,
)
from learners.settings import LearnerSettings
from plugins.states import TaskState


@dataclasses.dataclass(frozen=True)
class EpsGreedySettings(LearnerSettings):
    """Settings of the epsilon-greedy bandit.

    Attributes:
        epsilon: A constant in [0, 1] or "schedule".
        steps_per_state: N of the schedule (unused with a constant epsilon).
    """

    epsilon: float | str = 0.1
    steps_per_state: int = 100

    def validate(self) -> None:
        """Check epsilon and N."""
        self._set("epsilon", validate_epsilon(self.epsilon))
        self._set("steps_per_state", validate_steps_per_state(self.steps_per_state))


class EpsGreedyBandit(TabularLearner):
    """Epsilon-greedy: tables ``mean`` and ``pulls`` per state."""

    name = "eps-greedy"
    settings_class = EpsGreedySettings
    table_fields = (("mean", "float", 0.0), ("pulls", "int", 0))
    settings: EpsGreedySettings

    def epsilon(self, state: TaskState) -> float:
        """The exploration probability the next training step in ``state`` uses."""
        return current_epsilon(
            self.settings.epsilon, self.steps_in(state), self.settings.steps_per_state
        )

    def _select(self, state: TaskState, tables: dict[str, np.ndarray]) -> int:
        return epsilon_greedy(tables["mean"], self.epsilon(state), self._rng)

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
        tables["pulls"][action] += 1
        pulls = int(tables["pulls"][action])
        tables["mean"][action] += (reward - tables["mean"][action]) / pulls
