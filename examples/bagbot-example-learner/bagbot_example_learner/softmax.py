"""A softmax (Boltzmann) learner, written against bagbot's contract only.

Per state it keeps the sample mean of each action's rewards and picks action
a with probability exp(mean_a / T) / sum_b exp(mean_b / T), T being the
``temperature``. It implements the ``plugins.learner.Learner`` protocol
directly (no bagbot base class), to show everything a plugin must do: check
its arguments with the contract's errors, keep one seeded generator, and
save all of its state as JSON-ready data.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import numpy as np

from plugins.actions import ActionSpace
from plugins.errors import InvalidValueError, StateFileError, TerminalStateError
from plugins.states import TaskState


class SoftmaxLearner:
    """Boltzmann exploration over per-state sample means."""

    name = "softmax"

    def __init__(self, temperature: float = 0.1, seed: int | None = None) -> None:
        if not isinstance(temperature, int | float) or not (
            math.isfinite(temperature) and temperature > 0
        ):
            raise InvalidValueError("temperature", temperature, "a finite number > 0")
        if seed is not None and (not isinstance(seed, int) or seed < 0):
            raise InvalidValueError("seed", seed, "None or an integer >= 0")
        self.temperature = float(temperature)
        self.seed = seed
        self._rng = np.random.Generator(np.random.PCG64(seed))
        self._means: dict[TaskState, np.ndarray] = {}  # shape (space.size,)
        self._counts: dict[TaskState, np.ndarray] = {}

    @property
    def hyperparameters(self) -> dict[str, Any]:
        """What the factory is called with when a saved learner is loaded."""
        return {"temperature": self.temperature, "seed": self.seed}

    def _check(self, state: Any, space: Any) -> TaskState:
        """The active state, if ``space`` is its space (and of the known size)."""
        state = TaskState.parse(state)
        if state.is_terminal:
            raise TerminalStateError(state)
        if not isinstance(space, ActionSpace) or space.state != state:
            raise InvalidValueError("space", space, f"the action space of {state}")
        if state in self._means and self._means[state].size != space.size:
            raise InvalidValueError(
                "space size", space.size, f"{self._means[state].size} for {state}"
            )
        return state

    def _row(self, state: Any, space: ActionSpace) -> TaskState:
        """Check the arguments, then create the state's row on first sight."""
        state = self._check(state, space)
        if state not in self._means:
            self._means[state] = np.zeros(space.size)
            self._counts[state] = np.zeros(space.size, dtype=np.int64)
        return state

    def select(self, state: TaskState, space: ActionSpace) -> int:
        """Draw an action with softmax probabilities."""
        state = self._row(state, space)
        logits = self._means[state] / self.temperature
        weights = np.exp(logits - logits.max())  # shifted: no overflow
        return int(self._rng.choice(space.size, p=weights / weights.sum()))

    def greedy(self, state: TaskState, space: ActionSpace) -> int:
        """The action with the best mean; ties broken by the generator."""
        state = self._row(state, space)
        means = self._means[state]
        best = np.flatnonzero(means == means.max())
        return (
            int(best[self._rng.integers(best.size)]) if best.size > 1 else int(best[0])
        )

    def update(
        self,
        state: TaskState,
        space: ActionSpace,
        action: int,
        reward: float,
        next_state: TaskState,
        next_space: ActionSpace | None,
    ) -> None:
        """Fold ``reward`` into the sample mean of (state, action)."""
        self._check(state, space)  # every argument is checked before any change
        action = space.check_index(action)
        if not isinstance(reward, int | float) or not math.isfinite(reward):
            raise InvalidValueError("reward", reward, "a finite number")
        state = self._row(state, space)
        self._counts[state][action] += 1
        means = self._means[state]
        means[action] += (reward - means[action]) / self._counts[state][action]

    def state_dict(self) -> dict[str, Any]:
        """Means, counts and the generator state as JSON-ready data."""
        return {
            "rng": self._rng.bit_generator.state,
            "means": {s.label: m.tolist() for s, m in self._means.items()},
            "counts": {s.label: c.tolist() for s, c in self._counts.items()},
        }

    def load_state_dict(self, data: Mapping[str, Any]) -> None:
        """Restore :meth:`state_dict`'s output, or raise StateFileError."""
        try:
            means = {
                TaskState.parse(k): np.array(v, float) for k, v in data["means"].items()
            }
            counts = {
                TaskState.parse(k): np.array(v, np.int64)
                for k, v in data["counts"].items()
            }
            rng = np.random.Generator(np.random.PCG64())
            rng.bit_generator.state = data["rng"]
        except (KeyError, TypeError, ValueError, AttributeError) as exc:
            raise StateFileError(
                "<state dict>", f"not a softmax state: {exc!r}"
            ) from exc
        if means.keys() != counts.keys() or any(
            means[s].shape != counts[s].shape or means[s].ndim != 1 for s in means
        ):
            raise StateFileError("<state dict>", "means and counts do not match")
        self._means, self._counts, self._rng = means, counts, rng
