"""The Learner protocol every learning plugin implements.

A learner chooses an action index in the action space of the current state and
learns from the reward. It never sees pose points: positions change every
frame, indices do not. Saving goes through ``state_dict`` (JSON-ready, no numpy
types) so a run can be checkpointed and resumed bit-for-bit.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from typing import Any, Protocol, runtime_checkable

from plugins.actions import ActionSpace
from plugins.states import TaskState


@runtime_checkable
class Learner(Protocol):
    """A learning algorithm over the bagging task's discrete action spaces."""

    #: Registry name the learner was built under, e.g. "pi-learning".
    name: str

    # Optional (not part of the structural check): ``max_actions: int``, the
    # most actions a state's space may have (the deep baselines' Discrete(81));
    # a run whose [perception] grids give more is refused before it starts.

    def select(self, state: TaskState, space: ActionSpace) -> int:
        """Choose an action index for training (may explore)."""
        ...

    def greedy(self, state: TaskState, space: ActionSpace) -> int:
        """The best action index by the learner's estimate (no exploration)."""
        ...

    def update(
        self,
        state: TaskState,
        space: ActionSpace,
        action: int,
        reward: float,
        next_state: TaskState,
        next_space: ActionSpace | None,
    ) -> None:
        """Learn from one transition; ``next_space`` is None for terminal states."""
        ...

    def state_dict(self) -> dict[str, Any]:
        """Everything needed to continue identically, as JSON-ready data."""
        ...

    def load_state_dict(self, data: Mapping[str, Any]) -> None:
        """Restore what :meth:`state_dict` returned; raise StateFileError if unusable."""
        ...


#: A learner factory: called with keyword hyperparameters (``seed`` among them).
LearnerFactory = Callable[..., Learner]
