"""Pi-learning (Algorithm 1): a per-state Pi table, Eq. 5 update, epsilon-greedy, Eq. 7.

Pi(s, a) starts at zero for every affordable action of a state (Algorithm 1,
line 1). A training step picks an action epsilon-greedily (line 3), the world
returns the reward of Eq. 6 (line 4), and the table is updated (line 5) with
one of three rules, chosen by the ``update_rule`` setting, where ``m`` is the
number of times (s, a) was chosen, this time included:

- ``mean`` (default): Pi <- Pi + (R - Pi) / m, the incremental mean of the
  rewards of (s, a), which is what the paper's argument (Eqs. C2eq:016-018)
  calls for;
- ``paper``: Pi <- (Pi + R) / m, Eq. 5 as printed;
- ``last``: Pi <- R, what the authors' public code does.

The policy is Eq. 7, pi*(s) = argmax_a Pi(s, a), ties broken by the learner's
seeded generator. The update does not look at the next state.
"""

from __future__ import annotations

import dataclasses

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
from plugins.errors import expect_choice
from plugins.states import TaskState

UPDATE_RULES: tuple[str, ...] = ("mean", "paper", "last")


@dataclasses.dataclass(frozen=True)
class PiLearningSettings(LearnerSettings):
    """Settings of Pi-learning.

    Attributes:
        update_rule: "mean", "paper" or "last" (see the module docstring).
        epsilon: "schedule" (0.05 + 0.95 * max(0, 1 - n_s / N)) or a constant in [0, 1].
        steps_per_state: N of the schedule, the training steps planned per state
            (the paper trains 10, 30, 50 or 100).
    """

    update_rule: str = "mean"
    epsilon: float | str = SCHEDULE
    steps_per_state: int = 100

    def validate(self) -> None:
        """Check the update rule, epsilon and N."""
        expect_choice("update_rule", self.update_rule, UPDATE_RULES)
        self._set("epsilon", validate_epsilon(self.epsilon))
        self._set("steps_per_state", validate_steps_per_state(self.steps_per_state))


def pi_update(pi_value: float, reward: float, visits: int, rule: str) -> float:
    """One Eq. 5 update of Pi(s, a); ``visits`` is m, this visit included (m >= 1)."""
    if rule == "mean":
        return pi_value + (reward - pi_value) / visits
    if rule == "paper":
        return (pi_value + reward) / visits
    if rule == "last":
        return reward
    expect_choice("update_rule", rule, UPDATE_RULES)
    raise AssertionError("unreachable")  # pragma: no cover


class PiLearner(TabularLearner):
    """Pi-learning: table ``pi`` (values) and ``visits`` (m) per state."""

    name = "pi-learning"
    settings_class = PiLearningSettings
    table_fields = (("pi", "float", 0.0), ("visits", "int", 0))
    settings: PiLearningSettings

    def epsilon(self, state: TaskState) -> float:
        """The exploration probability the next training step in ``state`` uses."""
        return current_epsilon(
            self.settings.epsilon, self.steps_in(state), self.settings.steps_per_state
        )

    def _select(self, state: TaskState, tables: dict[str, np.ndarray]) -> int:
        # Algorithm 1, line 3: with probability epsilon a uniform affordable action.
        return epsilon_greedy(tables["pi"], self.epsilon(state), self._rng)

    def _greedy(self, state: TaskState, tables: dict[str, np.ndarray]) -> int:
        # Eq. 7: pi*(s) = argmax_a Pi(s, a).
        return argmax_random_tie(tables["pi"], self._rng)

    def _update(
        self,
        state: TaskState,
        tables: dict[str, np.ndarray],
        action: int,
        reward: float,
        next_state: TaskState,
        next_tables: dict[str, np.ndarray] | None,
    ) -> None:
        # Algorithm 1, line 5 / Eq. 5: independent of the next state.
        tables["visits"][action] += 1
        visits = int(tables["visits"][action])
        tables["pi"][action] = pi_update(
            float(tables["pi"][action]), reward, visits, self.settings.update_rule
        )
