"""What the three deep baselines share: the Learner protocol over one sb3 model.

A :class:`Sb3Learner` holds one stable-baselines3 model (built on
:class:`SpacesOnly`, an environment that only declares the spaces: the
project's loop, not ``model.learn``, drives the steps) and drives its parts
one step at a time: ``select`` runs the policy on the encoded observation
(:mod:`learners.baselines.encoding`), ``update`` stores the transition in
sb3's replay or rollout buffer and calls sb3's ``train()`` when the
algorithm would. Every call into sb3 runs inside the learner's own random
streams (:class:`learners.baselines.codec.RandomStreams`).

Arguments are checked before anything changes, with the same checks and
errors as the tabular learners. ``state_dict`` holds the settings, the
random streams, the per-state step counts, the network weights, the
optimiser state, the buffer and sb3's counters, as JSON data; loading
checks all of it (shapes and dtypes against this learner's model) before
anything is replaced.
"""

from __future__ import annotations

import copy
import logging
from collections.abc import Mapping
from typing import Any, ClassVar

import gymnasium
import numpy as np
import torch
from stable_baselines3.common.logger import Logger

from learners.baselines import encoding
from learners.baselines.codec import IN_MEMORY, RandomStreams, from_json, to_json
from learners.baselines.settings import BaselineSettings
from learners.checks import check_next, check_reward, check_space, check_state
from learners.settings import build_settings
from plugins.actions import ActionSpace
from plugins.errors import InvalidValueError, StateFileError, TerminalStateError
from plugins.states import ACTIVE_STATES, TaskState

log = logging.getLogger(__name__)

STATE_KEYS = {"settings", "rng", "steps", "model"}


class SpacesOnly(gymnasium.Env):
    """Declares the baselines' spaces for building an sb3 model; it is never stepped."""

    def __init__(self) -> None:
        super().__init__()
        self.observation_space = gymnasium.spaces.Box(
            encoding.LOW,
            encoding.HIGH,
            shape=(encoding.observation_size(),),
            dtype=np.float32,
        )
        self.action_space = gymnasium.spaces.Discrete(encoding.N_ACTIONS)

    def reset(self, *, seed: int | None = None, options: dict | None = None):  # type: ignore[override]
        """Never called: the project's loop drives the steps."""
        raise NotImplementedError("SpacesOnly only declares spaces")

    def step(self, action: Any):  # type: ignore[override]
        """Never called: the project's loop drives the steps."""
        raise NotImplementedError("SpacesOnly only declares spaces")


def as_tensor(observation: np.ndarray) -> torch.Tensor:
    """(1, obs) float32 tensor of one observation."""
    return torch.as_tensor(observation[None, :], dtype=torch.float32)


def masked_argmax(values: torch.Tensor, mask: np.ndarray) -> int:
    """The index of the largest of ``values`` (1, 81) among ``mask`` (81,) (lowest on ties)."""
    scores = values.detach().reshape(-1).clone()
    scores[~torch.as_tensor(mask)] = -torch.inf
    return int(torch.argmax(scores))


class Sb3Learner:
    """Base of the deep baselines (see module docstring).

    Subclasses set ``name`` and ``settings_class`` and implement
    ``_build_model``, ``_select``, ``_greedy``, ``_store`` and the lists of
    buffer arrays and counters to save (``buffer_fields``, ``counter_fields``).
    """

    name: ClassVar[str] = ""
    settings_class: ClassVar[type[BaselineSettings]] = BaselineSettings
    #: The most actions a space may have: the networks' Discrete(81).
    max_actions: ClassVar[int] = encoding.N_ACTIONS
    #: Arrays of the model's buffer saved in the state.
    buffer_fields: ClassVar[tuple[str, ...]] = ()
    #: Scalar attributes of the buffer saved in the state.
    buffer_scalars: ClassVar[tuple[str, ...]] = ("pos", "full")
    #: Scalar attributes of the sb3 model saved in the state.
    counter_fields: ClassVar[tuple[str, ...]] = ("num_timesteps", "_n_updates")

    def __init__(
        self, settings: BaselineSettings | None = None, **overrides: Any
    ) -> None:
        self.settings = build_settings(self.settings_class, settings, overrides)
        torch.set_num_threads(1)  # tiny networks: threads cost more than they give
        self._streams = RandomStreams(self.settings.seed)
        self._steps: dict[TaskState, int] = {}
        with self._streams.active():
            self.model = self._build_model(SpacesOnly())
        self.model.set_logger(Logger(folder=None, output_formats=[]))

    # -- what subclasses implement -------------------------------------------------

    def _build_model(self, env: gymnasium.Env) -> Any:
        raise NotImplementedError

    def _select(self, state: TaskState, obs: np.ndarray, mask: np.ndarray) -> int:
        raise NotImplementedError

    def _greedy(self, obs: np.ndarray, mask: np.ndarray) -> int:
        raise NotImplementedError

    def _store(
        self,
        obs: np.ndarray,
        mask: np.ndarray,
        action: int,
        reward: float,
        next_obs: np.ndarray,
        done: bool,
    ) -> None:
        """Put one transition into the buffer and train when the algorithm would."""
        raise NotImplementedError

    @property
    def buffer(self) -> Any:
        """The model's replay or rollout buffer."""
        raise NotImplementedError

    # -- the Learner protocol ------------------------------------------------------

    @property
    def hyperparameters(self) -> dict[str, Any]:
        """The settings as JSON-ready data (what a saved file rebuilds the learner from)."""
        return self.settings.to_dict()

    @property
    def total_steps(self) -> int:
        """The training budget the schedules assume: N steps in each of s0..s3."""
        return self.settings.steps_per_state * len(ACTIVE_STATES)

    def steps_in(self, state: TaskState) -> int:
        """Training steps (updates) taken so far in ``state``."""
        return self._steps.get(TaskState.parse(state), 0)

    def _observe(
        self, state: Any, space: Any
    ) -> tuple[TaskState, np.ndarray, np.ndarray]:
        state = check_state(state)
        space = encoding.check_fits(check_space(state, space))
        return state, encoding.encode(state, space), encoding.action_mask(space)

    def select(self, state: TaskState, space: ActionSpace) -> int:
        """Choose an action index for training (explores as the algorithm does)."""
        state, obs, mask = self._observe(state, space)
        with self._streams.active(), torch.no_grad():
            return self._select(state, obs, mask)

    def greedy(self, state: TaskState, space: ActionSpace) -> int:
        """The best action of the space by the current network (no randomness)."""
        _, obs, mask = self._observe(state, space)
        with torch.no_grad():
            return self._greedy(obs, mask)

    def update(
        self,
        state: TaskState,
        space: ActionSpace,
        action: int,
        reward: float,
        next_state: TaskState,
        next_space: ActionSpace | None,
    ) -> None:
        """Learn from one transition; this counts as one training step in ``state``."""
        state, obs, mask = self._observe(state, space)
        action = space.check_index(action)
        reward = check_reward(reward)
        next_state, next_space = check_next(next_state, next_space)
        if next_space is not None:
            encoding.check_fits(next_space)
        next_obs = encoding.encode(next_state, next_space)
        with self._streams.active():
            self.model.num_timesteps += 1
            self.model._update_current_progress_remaining(
                self.model.num_timesteps,
                max(self.total_steps, self.model.num_timesteps),
            )
            self._store(obs, mask, action, reward, next_obs, next_state.is_terminal)
        self._steps[state] = self._steps.get(state, 0) + 1

    # -- saving ----------------------------------------------------------------------

    def state_dict(self) -> dict[str, Any]:
        """Settings, random streams, step counts, weights, optimiser, buffer, counters."""
        settings = self.hyperparameters
        settings.pop("seed", None)  # the streams below supersede the seed
        buffer = self.buffer
        model = {
            "policy": to_json(self.model.policy.state_dict()),
            "optimizer": to_json(self.model.policy.optimizer.state_dict()),
            "buffer": {
                name: to_json(getattr(buffer, name)) for name in self.buffer_fields
            },
            "buffer_scalars": {
                n: _scalar(getattr(buffer, n)) for n in self.buffer_scalars
            },
            "counters": {
                n: _scalar(getattr(self.model, n)) for n in self.counter_fields
            },
        }
        return {
            "settings": settings,
            "rng": self._streams.state_dict(),
            "steps": {s.label: n for s, n in sorted(self._steps.items())},
            "model": model,
        }

    def load_state_dict(self, data: Mapping[str, Any]) -> None:
        """Restore :meth:`state_dict`'s output; StateFileError if it cannot be used."""
        if not isinstance(data, Mapping) or set(data) != STATE_KEYS:
            got = sorted(data) if isinstance(data, Mapping) else type(data).__name__
            raise StateFileError(
                IN_MEMORY,
                f"state must hold exactly {', '.join(sorted(STATE_KEYS))} (got {got})",
            )
        own = self.hyperparameters
        own.pop("seed", None)
        if data["settings"] != own:
            raise StateFileError(
                IN_MEMORY,
                f"settings differ from this learner's: {data['settings']!r} vs {own!r}",
            )
        steps = _restore_steps(data["steps"])
        streams = copy.deepcopy(self._streams)
        streams.load_state_dict(data["rng"])
        policy, buffer, counters = self._restore_model(data["model"])
        # Everything was checked: replace.
        self._streams, self._steps = streams, steps
        self._install(policy, buffer)
        for name, value in counters.items():
            setattr(self.model, name, value)

    def _install(self, policy: Any, buffer: Any) -> None:
        """Make ``policy`` and ``buffer`` the model's (subclasses refresh their aliases)."""
        self.model.policy = policy

    def _restore_model(self, saved: Any) -> tuple[Any, Any, dict[str, Any]]:
        keys = {"policy", "optimizer", "buffer", "buffer_scalars", "counters"}
        if not isinstance(saved, Mapping) or set(saved) != keys:
            raise StateFileError(
                IN_MEMORY, f"model state must hold {', '.join(sorted(keys))}"
            )
        policy = copy.deepcopy(self.model.policy)
        weights = from_json(saved["policy"])
        _check_tensors("policy", policy.state_dict(), weights)
        try:
            policy.load_state_dict(weights)
            policy.optimizer.load_state_dict(from_json(saved["optimizer"]))
        except (RuntimeError, ValueError, KeyError, TypeError) as exc:
            raise StateFileError(
                IN_MEMORY, f"network or optimiser state refused: {exc}"
            ) from None
        buffer = copy.deepcopy(self.buffer)
        arrays = saved["buffer"]
        if not isinstance(arrays, Mapping) or set(arrays) != set(self.buffer_fields):
            raise StateFileError(
                IN_MEMORY, f"buffer must hold {', '.join(self.buffer_fields)}"
            )
        for name in self.buffer_fields:
            value = from_json(arrays[name])
            current = getattr(buffer, name)
            if (
                not isinstance(value, np.ndarray)
                or value.shape != current.shape
                or value.dtype != current.dtype
            ):
                raise StateFileError(
                    IN_MEMORY,
                    f"buffer.{name} must be a {current.dtype} array of shape {current.shape}",
                )
            setattr(buffer, name, value)
        for group, names, target in (
            ("buffer_scalars", self.buffer_scalars, buffer),
            ("counters", self.counter_fields, None),
        ):
            values = saved[group]
            if not isinstance(values, Mapping) or set(values) != set(names):
                raise StateFileError(IN_MEMORY, f"{group} must hold {', '.join(names)}")
            for name in names:
                if not isinstance(values[name], bool | int | float):
                    raise StateFileError(IN_MEMORY, f"{group}.{name} must be a number")
                if target is not None:
                    setattr(target, name, values[name])
        return policy, buffer, dict(saved["counters"])


def _scalar(value: Any) -> bool | int | float:
    if isinstance(value, bool | np.bool_):
        return bool(value)
    if isinstance(value, int | np.integer):
        return int(value)
    return float(value)


def _check_tensors(what: str, expected: Mapping[str, torch.Tensor], given: Any) -> None:
    """``given`` has exactly ``expected``'s keys, shapes and dtypes."""
    if not isinstance(given, Mapping) or set(given) != set(expected):
        raise StateFileError(
            IN_MEMORY, f"{what} weights do not match this learner's network"
        )
    for key, tensor in expected.items():
        value = given[key]
        if (
            not isinstance(value, torch.Tensor)
            or value.shape != tensor.shape
            or value.dtype != tensor.dtype
        ):
            raise StateFileError(
                IN_MEMORY,
                f"{what}.{key} must be a {tensor.dtype} tensor of shape {tuple(tensor.shape)}",
            )


def _restore_steps(saved: Any) -> dict[TaskState, int]:
    if not isinstance(saved, Mapping):
        raise StateFileError(IN_MEMORY, "steps must be an object keyed by s0..s3")
    steps = {}
    for label, count in saved.items():
        try:
            state = check_state(label)
        except (InvalidValueError, TerminalStateError) as exc:
            raise StateFileError(IN_MEMORY, f"bad state {label!r}: {exc}") from None
        if not isinstance(count, int) or isinstance(count, bool) or count < 0:
            raise StateFileError(IN_MEMORY, f"steps of {label} must be an integer >= 0")
        steps[state] = count
    return steps
