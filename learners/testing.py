"""The conformance check every learner, built-in or third-party, must pass.

``check_learner(factory, **kwargs)`` builds learners with
``factory(seed=..., **kwargs)`` and drives them through a scripted stochastic
stand-in for the four task steps (default action spaces of s0..s3). It raises
AssertionError with a message saying what failed when:

- two learners with the same seed, on the same task, make different choices
  or end with different ``state_dict``s (or the state is not JSON data);
- a learner saved to JSON text mid-run and loaded into a learner built with
  another seed does not continue exactly as the original;
- a learner ever selects (or calls greedy) an index outside the action space,
  on default and on small odd-sized spaces, over many steps;
- a learner accepts bad arguments: actions asked for in s4 / s5
  (TerminalStateError), an action index outside the space (ActionIndexError),
  a NaN or infinite reward or the space of another state (InvalidValueError),
  or changes its state when rejecting them.

Use it in a plugin's own tests::

    from learners.testing import check_learner
    def test_conformance():
        check_learner(MyLearner, temperature=0.2)
"""

from __future__ import annotations

import copy
import json
import math
import numbers
from collections.abc import Callable
from typing import Any

import numpy as np

from learners.persistence import dumps, loads
from plugins.actions import DEFAULT_ACTION_SIZES, ActionSpace
from plugins.errors import (
    ActionIndexError,
    BagbotError,
    InvalidValueError,
    TerminalStateError,
)
from plugins.learner import Learner
from plugins.states import ACTIVE_STATES, TaskState

SEED = 20240611
OTHER_SEED = 97
REPRO_STEPS = 300
RESUME_STEPS = 150
RANGE_STEPS = 2000
#: Odd, small spaces for the range check: (|P_s|, |D_s|) per state.
SMALL_SIZES: dict[TaskState, tuple[int, int]] = {
    TaskState.FOLDED: (1, 1),
    TaskState.EXPANDED: (2, 3),
    TaskState.OPENED: (1, 5),
    TaskState.OBJECT_IN_OPENING: (7, 1),
}


class ScriptedTask:
    """A seeded stochastic four-step chain with hidden per-action qualities.

    Each action of each state has a hidden quality q in [0, 1]: the chance of
    moving on to the next step, and (in s0..s2) the mean of a noisy reward in
    [0, 1]; in s3 the reward is +1 on success, -0.1 otherwise (as Eq. 6).
    A step may also fail the episode (s5, 5 %). After a terminal state the
    next episode starts in a random active state, so all four get visited.
    """

    def __init__(
        self, seed: int, sizes: dict[TaskState, tuple[int, int]] | None = None
    ) -> None:
        sizes = sizes or DEFAULT_ACTION_SIZES
        self.rng = np.random.default_rng(seed)
        self.spaces = {s: ActionSpace(s, *sizes[s]) for s in ACTIVE_STATES}
        self.quality = {
            s: self.rng.uniform(0.0, 1.0, self.spaces[s].size) for s in ACTIVE_STATES
        }
        self.state = TaskState.FOLDED

    def step(self, learner: Learner) -> tuple[int, int | None]:
        """One training step of ``learner``; returns (selected, greedy or None)."""
        state, space = self.state, self.spaces[self.state]
        action = learner.select(state, space)
        _assert_index(learner, action, space, "select")
        q = float(self.quality[state][action])
        success = self.rng.random() < q
        if state == TaskState.OBJECT_IN_OPENING:
            next_state = TaskState.SUCCESS if success else TaskState.FAILURE
            reward = 1.0 if success else -0.1
        else:
            reward = float(np.clip(q + self.rng.normal(0.0, 0.1), 0.0, 1.0))
            if self.rng.random() < 0.05:
                next_state = TaskState.FAILURE
            elif success:
                next_state = TaskState(int(state) + 1)
            else:
                next_state = state
        next_space = None if next_state.is_terminal else self.spaces[next_state]
        learner.update(state, space, action, reward, next_state, next_space)
        greedy = None
        if self.rng.random() < 0.2:
            greedy = learner.greedy(state, space)
            _assert_index(learner, greedy, space, "greedy")
        if next_state.is_terminal:
            next_state = ACTIVE_STATES[int(self.rng.integers(len(ACTIVE_STATES)))]
        self.state = next_state
        return action, greedy


def run(
    learner: Learner, task: ScriptedTask, steps: int
) -> list[tuple[int, int | None]]:
    """Drive ``learner`` for ``steps`` training steps on ``task``."""
    return [task.step(learner) for _ in range(steps)]


def _assert_index(
    learner: Learner, index: Any, space: ActionSpace, method: str
) -> None:
    ok = (
        isinstance(index, numbers.Integral)
        and not isinstance(index, bool)
        and 0 <= index < space.size
    )
    if not ok:
        raise AssertionError(
            f"{learner.name}.{method} returned {index!r} in {space.state}, "
            f"expected an int in [0, {space.size - 1}]"
        )


def _first_difference(a: list[Any], b: list[Any]) -> int:
    """Index of the first differing element of two equally long traces."""
    return next(i for i, (x, y) in enumerate(zip(a, b, strict=True)) if x != y)


def _state_json(learner: Learner) -> str:
    try:
        return json.dumps(learner.state_dict(), sort_keys=True, allow_nan=False)
    except (TypeError, ValueError) as exc:
        raise AssertionError(
            f"{learner.name}.state_dict() is not JSON data (no numpy types, NaN "
            f"or infinity allowed): {exc}"
        ) from exc


def _expect(
    learner: Learner, error: type[BaseException], call: Callable[[], Any], what: str
) -> None:
    try:
        call()
    except error:
        return
    except Exception as exc:  # the wrong error is a failure too
        raise AssertionError(
            f"{learner.name}: {what} raised {type(exc).__name__}: {exc}; "
            f"expected {error.__name__}"
        ) from exc
    raise AssertionError(
        f"{learner.name}: {what} was accepted; expected {error.__name__}"
    )


def _assert_same_run(
    a: tuple[Learner, list[Any]],
    b: tuple[Learner, list[Any]],
    diverged: str,
    state_differs: str,
) -> None:
    """Two (learner, trace) runs made the same choices and ended in the same state."""
    (first, trace_a), (second, trace_b) = a, b
    if trace_a != trace_b:
        at = _first_difference(trace_a, trace_b)
        raise AssertionError(
            f"{first.name}: {diverged} at step {at}: {trace_a[at]} vs {trace_b[at]}"
        )
    if _state_json(first) != _state_json(second):
        raise AssertionError(f"{first.name}: {state_differs}")


def check_reproducible(factory: Callable[..., Learner], **kwargs: Any) -> None:
    """Same seed, same task: same selections and the same final state_dict."""
    first, second = factory(seed=SEED, **kwargs), factory(seed=SEED, **kwargs)
    trace_a = run(first, ScriptedTask(SEED), REPRO_STEPS)
    trace_b = run(second, ScriptedTask(SEED), REPRO_STEPS)
    _assert_same_run(
        (first, trace_a),
        (second, trace_b),
        f"two runs with seed {SEED} diverge",
        "same seed, same choices, different state_dict",
    )


def check_resume(factory: Callable[..., Learner], **kwargs: Any) -> None:
    """A JSON save/load mid-run continues exactly like the run that was not saved."""
    original = factory(seed=SEED, **kwargs)
    task = ScriptedTask(SEED + 1)
    run(original, task, RESUME_STEPS)
    text = dumps(original)

    def rebuild(**params: Any) -> Learner:
        # Another seed: only a restored generator state can make the runs agree.
        return factory(**{**kwargs, **params, "seed": OTHER_SEED})

    try:
        restored = loads(text, rebuild)
    except BagbotError as exc:
        raise AssertionError(
            f"{original.name}: its own saved state fails to load: {exc}"
        ) from exc
    if _state_json(restored) != _state_json(original):
        raise AssertionError(f"{original.name}: state_dict differs right after loading")
    task_copy = copy.deepcopy(task)
    trace_a = run(original, task, RESUME_STEPS)
    trace_b = run(restored, task_copy, RESUME_STEPS)
    _assert_same_run(
        (original, trace_a),
        (restored, trace_b),
        "after save/load (is the generator state saved?) the run diverges",
        "after save/load the final state differs",
    )


def check_index_range(factory: Callable[..., Learner], **kwargs: Any) -> None:
    """Only indices inside the space are selected, on default and small spaces."""
    for sizes in (DEFAULT_ACTION_SIZES, SMALL_SIZES):
        learner = factory(seed=SEED + 2, **kwargs)
        run(learner, ScriptedTask(SEED + 2, sizes), RANGE_STEPS // 2)


def check_rejects_bad_arguments(factory: Callable[..., Learner], **kwargs: Any) -> None:
    """Terminal states, out-of-range actions and non-finite rewards are rejected."""
    learner = factory(seed=SEED, **kwargs)
    run(learner, ScriptedTask(SEED + 3), 20)
    before = _state_json(learner)
    s0 = ActionSpace.default(TaskState.FOLDED)
    s1 = ActionSpace.default(TaskState.EXPANDED)
    for terminal in (TaskState.SUCCESS, TaskState.FAILURE):
        _expect(
            learner,
            TerminalStateError,
            lambda t=terminal: learner.select(t, s0),
            f"select({terminal.label}, ...)",
        )
        _expect(
            learner,
            TerminalStateError,
            lambda t=terminal: learner.greedy(t, s0),
            f"greedy({terminal.label}, ...)",
        )
        _expect(
            learner,
            TerminalStateError,
            lambda t=terminal: learner.update(t, s0, 0, 0.5, TaskState.EXPANDED, s1),
            f"update({terminal.label}, ...)",
        )
    for bad_index in (s0.size, -1, s0.size + 7):
        _expect(
            learner,
            ActionIndexError,
            lambda a=bad_index: learner.update(
                TaskState.FOLDED, s0, a, 0.5, TaskState.EXPANDED, s1
            ),
            f"update with action {bad_index} (space size {s0.size})",
        )
    for bad_reward in (math.nan, math.inf, -math.inf):
        _expect(
            learner,
            InvalidValueError,
            lambda r=bad_reward: learner.update(
                TaskState.FOLDED, s0, 0, r, TaskState.EXPANDED, s1
            ),
            f"update with reward {bad_reward}",
        )
    # The space of another state would silently mix up two states' indices.
    for call, what in (
        (lambda: learner.select(TaskState.FOLDED, s1), "select(s0, space of s1)"),
        (lambda: learner.greedy(TaskState.FOLDED, s1), "greedy(s0, space of s1)"),
        (
            lambda: learner.update(
                TaskState.FOLDED, s1, 0, 0.5, TaskState.EXPANDED, s1
            ),
            "update(s0, space of s1, ...)",
        ),
    ):
        _expect(learner, InvalidValueError, call, what)
    if _state_json(learner) != before:
        raise AssertionError(
            f"{learner.name}: a rejected call changed the learner's state"
        )


def check_learner(factory: Callable[..., Learner], **kwargs: Any) -> None:
    """Run every conformance check on ``factory(seed=..., **kwargs)``.

    Raises:
        AssertionError: naming the learner and the first check it fails.
    """
    probe = factory(seed=SEED, **kwargs)
    if not isinstance(probe, Learner):
        raise AssertionError(
            f"{factory!r} built {type(probe).__name__}, which lacks Learner methods "
            "(select, greedy, update, state_dict, load_state_dict, name)"
        )
    if not isinstance(probe.name, str) or not probe.name:
        raise AssertionError(f"{type(probe).__name__}.name must be a non-empty string")
    check_reproducible(factory, **kwargs)
    check_resume(factory, **kwargs)
    check_index_range(factory, **kwargs)
    check_rejects_bad_arguments(factory, **kwargs)
