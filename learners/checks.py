"""Argument checks of the Learner protocol's methods, shared by the built-in learners.

Each returns the checked (normalised) value or raises a BagbotError naming
the value and what was expected, before a learner changes anything.
"""

from __future__ import annotations

import math
import numbers
from typing import Any

from plugins.actions import ActionSpace
from plugins.errors import InvalidValueError, TerminalStateError
from plugins.states import TaskState


def check_state(state: Any) -> TaskState:
    """The active TaskState of ``state``; TerminalStateError for s4 and s5."""
    state = TaskState.parse(state)
    if state.is_terminal:
        raise TerminalStateError(state)
    return state


def check_space(state: TaskState, space: Any) -> ActionSpace:
    """``space`` if it is the ActionSpace of ``state``."""
    if not isinstance(space, ActionSpace):
        raise InvalidValueError("space", space, f"an ActionSpace of {state}")
    if space.state != state:
        raise InvalidValueError(
            "space", space.state.label, f"the action space of {state}"
        )
    return space


def check_reward(reward: Any) -> float:
    """``reward`` as a finite float."""
    if (
        not isinstance(reward, numbers.Real)
        or isinstance(reward, bool)
        or not math.isfinite(float(reward))
    ):
        raise InvalidValueError("reward", reward, "a finite number")
    return float(reward)


def check_next(
    next_state: Any, next_space: Any
) -> tuple[TaskState, ActionSpace | None]:
    """The next state and its space.

    A terminal next state has no space (passing one is an error). A
    non-terminal next state may come without one, e.g. when perception found
    no pose points in the next frame; learners then use what they already know
    of that state.
    """
    next_state = TaskState.parse(next_state)
    if next_state.is_terminal:
        if next_space is not None:
            raise InvalidValueError(
                "next_space", next_space, f"None, since {next_state} is terminal"
            )
        return next_state, None
    if next_space is None:
        return next_state, None
    return next_state, check_space(next_state, next_space)
