"""A toy stand-in for the four task steps, to exercise learners without images or a robot.

Each action index of each active state has a hidden success probability.
Most actions are poor (Beta(1, 3) scaled to at most 0.6); a few (one in
twenty, at least one) are good, 0.75 to 0.95. A step succeeds with that
probability. Rewards imitate Eq. 6, in [-0.1, 1]:

- s0, s1 (bag / opening area over its maximum) and s2 (1 - distance of the
  object to the opening centre): a success reads 0.8..1; a failure reads
  about 0.6 times the success probability, plus noise, capped at 0.8;
- s3: +1 when the bag is carried with the object in it, else -0.1.

A success moves on to the next step (s3 to s4); a failure stays in the same
state (s3 to s5). This is *not* the simulated bag world: no areas, no pose
points, no physics; it only has the shape of the learning problem (per-state
action spaces of the default sizes, noisy rewards, a few good actions).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from plugins.actions import DEFAULT_ACTION_SIZES, ActionSpace
from plugins.errors import InvalidValueError
from plugins.learner import Learner
from plugins.states import ACTIVE_STATES, TaskState

#: Fraction of actions per state that are good.
GOOD_FRACTION = 1 / 20


@dataclass(frozen=True)
class ToyOutcome:
    """The result of one toy step."""

    reward: float
    next_state: TaskState
    success: bool


@dataclass(frozen=True)
class ToyResult:
    """What one learner did on the toy task.

    Attributes:
        learner: Registry name of the learner.
        mean_reward: Mean training reward per task step (s0..s3).
        greedy_success: Hidden success probability of the greedy action per step.
        best_success: The best achievable success probability per step.
    """

    learner: str
    mean_reward: dict[TaskState, float]
    greedy_success: dict[TaskState, float]
    best_success: dict[TaskState, float]

    @property
    def chain_success(self) -> float:
        """Chance that the greedy policy does all four steps in a row (from step 1)."""
        return float(np.prod([self.greedy_success[s] for s in ACTIVE_STATES]))


class ToyTask:
    """Hidden per-action success probabilities and an outcome generator."""

    def __init__(self, seed: int = 0, run: int = 0, noise_sd: float = 0.05) -> None:
        if not isinstance(seed, int) or seed < 0:
            raise InvalidValueError("seed", seed, "an integer >= 0")
        if not noise_sd >= 0:
            raise InvalidValueError("noise_sd", noise_sd, "a number >= 0")
        hidden = np.random.default_rng(seed)
        self.spaces = {
            s: ActionSpace(s, *DEFAULT_ACTION_SIZES[s]) for s in ACTIVE_STATES
        }
        self.success_probability: dict[TaskState, np.ndarray] = {}
        for state, space in self.spaces.items():
            p = 0.6 * hidden.beta(1.0, 3.0, space.size)
            n_good = max(1, round(space.size * GOOD_FRACTION))
            good = hidden.choice(space.size, size=n_good, replace=False)
            p[good] = hidden.uniform(0.75, 0.95, n_good)
            self.success_probability[state] = p
        # Outcomes of one training run: the same problem, another random stream.
        self._rng = np.random.default_rng([seed, run])
        self.noise_sd = float(noise_sd)

    def step(self, state: TaskState, action: int) -> ToyOutcome:
        """Perform ``action`` in ``state``."""
        state = TaskState.parse(state)
        action = self.spaces[state].check_index(action)
        p = float(self.success_probability[state][action])
        success = bool(self._rng.random() < p)
        if state == TaskState.OBJECT_IN_OPENING:
            next_state = TaskState.SUCCESS if success else TaskState.FAILURE
            return ToyOutcome(1.0 if success else -0.1, next_state, success)
        if success:
            reward = float(self._rng.uniform(0.8, 1.0))
            next_state = TaskState(int(state) + 1)
        else:
            reading = 0.6 * p + self._rng.normal(0.0, self.noise_sd)
            reward = float(np.clip(reading, 0.0, 0.8))
            next_state = state
        return ToyOutcome(reward, next_state, success)

    def space_of(self, state: TaskState) -> ActionSpace | None:
        """The action space of ``state``; None for terminal states."""
        return None if state.is_terminal else self.spaces[state]


def train_and_evaluate(
    name: str, learner: Learner, task: ToyTask, steps_per_state: int
) -> ToyResult:
    """Train ``steps_per_state`` steps in each state (as the paper does), then go greedy."""
    if not isinstance(steps_per_state, int) or steps_per_state < 1:
        raise InvalidValueError("steps_per_state", steps_per_state, "an integer >= 1")
    mean_reward: dict[TaskState, float] = {}
    for state in ACTIVE_STATES:
        space = task.spaces[state]
        total = 0.0
        for _ in range(steps_per_state):
            action = learner.select(state, space)
            outcome = task.step(state, action)
            learner.update(
                state,
                space,
                action,
                outcome.reward,
                outcome.next_state,
                task.space_of(outcome.next_state),
            )
            total += outcome.reward
        mean_reward[state] = total / steps_per_state
    greedy = {
        s: float(task.success_probability[s][learner.greedy(s, task.spaces[s])])
        for s in ACTIVE_STATES
    }
    best = {s: float(task.success_probability[s].max()) for s in ACTIVE_STATES}
    return ToyResult(name, mean_reward, greedy, best)
