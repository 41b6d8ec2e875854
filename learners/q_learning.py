"""Tabular Q-learning, Eq. C2eq:2, with the same epsilon options as Pi-learning.

Q(s, a) <- Q(s, a) + alpha * [R(s, a) + gamma * max_a' Q(s', a') - Q(s, a)]

A terminal next state (s4 SUCCESS, s5 FAILURE) has value 0, so its target is
the reward alone. The next state's table is created (at zero) when first met,
which checks its space size like any other. A non-terminal next state passed
without its space (no pose points in the next frame) is valued by the table
the learner already has for it, or 0 if it has none.
"""

from __future__ import annotations

import dataclasses
import math
import numbers
from typing import Any

import numpy as np

from learners.base import TabularLearner
from learners.exploration import (
    SCHEDULE,
    argmax_random_tie,
    current_epsilon,
    epsilon_greedy,
    validate_epsilon,
    validate_steps_per_state,
)
from learners.settings import LearnerSettings
from plugins.errors import InvalidValueError
from plugins.states import TaskState


def _real(name: str, value: Any, low: float, high: float, low_open: bool) -> float:
    ok = (
        isinstance(value, numbers.Real)
        and not isinstance(value, bool)
        and math.isfinite(float(value))
        and (low < value if low_open else low <= value)
        and value <= high
    )
    if not ok:
        bracket = "(" if low_open else "["
        raise InvalidValueError(name, value, f"a number in {bracket}{low}, {high}]")
    return float(value)


@dataclasses.dataclass(frozen=True)
class QLearningSettings(LearnerSettings):
    """Settings of tabular Q-learning.

    Attributes:
        alpha: Learning rate in (0, 1]. The default is high because a real
            robot gives each (s, a) pair only a handful of samples.
        gamma: Discount factor in [0, 1].
        epsilon: "schedule" or a constant in [0, 1] (as Pi-learning).
        steps_per_state: N of the schedule.
    """

    alpha: float = 0.5
    gamma: float = 0.9
    epsilon: float | str = SCHEDULE
    steps_per_state: int = 100

    def validate(self) -> None:
        """Check alpha, gamma, epsilon and N."""
        self._set("alpha", _real("alpha", self.alpha, 0.0, 1.0, low_open=True))
        self._set("gamma", _real("gamma", self.gamma, 0.0, 1.0, low_open=False))
        self._set("epsilon", validate_epsilon(self.epsilon))
        self._set("steps_per_state", validate_steps_per_state(self.steps_per_state))


def q_update(
    q_value: float, reward: float, next_best: float, alpha: float, gamma: float
) -> float:
    """Eq. C2eq:2 for one pair; ``next_best`` is max_a' Q(s', a') (0 if terminal)."""
    return q_value + alpha * (reward + gamma * next_best - q_value)


class QLearner(TabularLearner):
    """Q-learning: table ``q`` (values) and ``visits`` per state."""

    name = "q-learning"
    settings_class = QLearningSettings
    table_fields = (("q", "float", 0.0), ("visits", "int", 0))
    settings: QLearningSettings

    def epsilon(self, state: TaskState) -> float:
        """The exploration probability the next training step in ``state`` uses."""
        return current_epsilon(
            self.settings.epsilon, self.steps_in(state), self.settings.steps_per_state
        )

    def _select(self, state: TaskState, tables: dict[str, np.ndarray]) -> int:
        return epsilon_greedy(tables["q"], self.epsilon(state), self._rng)

    def _greedy(self, state: TaskState, tables: dict[str, np.ndarray]) -> int:
        return argmax_random_tie(tables["q"], self._rng)

    def _update(
        self,
        state: TaskState,
        tables: dict[str, np.ndarray],
        action: int,
        reward: float,
        next_state: TaskState,
        next_tables: dict[str, np.ndarray] | None,
    ) -> None:
        # Terminal next states (and unseen states given without a space) are worth 0.
        next_best = float(next_tables["q"].max()) if next_tables is not None else 0.0
        tables["q"][action] = q_update(
            float(tables["q"][action]),
            reward,
            next_best,
            self.settings.alpha,
            self.settings.gamma,
        )
        tables["visits"][action] += 1
