"""A gymnasium environment over the project's loop: world, perception, planner, arm.

:class:`BaggingEnv` is the same loop a training run drives
(:class:`bagbot.pipeline.Loop` on the configured world: the sim bag with
rendered RGB-D, perception, the motion planner and the dry-run arm, or the
real cell with ``world = "real"``), seen through gymnasium's API:

- actions: ``Discrete(81)``; an index the current action space does not
  have is a step whose plan is refused (nothing moves, the state's
  minimum reward, as a refused plan in training); :meth:`action_masks`
  (what sb3-contrib's MaskablePPO asks for) and ``info["action_mask"]``
  say which indices the current space has;
- observations: the task state one-hot, the valid-row flags and the layout
  features of the current state's action space
  (:mod:`learners.baselines.encoding`, the same the baseline learners see);
- reward: Eq. 6 (:func:`bagbot.task.reward`); ``terminated`` when the task
  reaches s4 or s5; ``truncated`` after ``train.max_actions_per_episode``
  actions, when execution failed (the real cell needs a new set-up), or
  when a frame shows no pose points (nothing can be done; reset).

``reset(options={"start_step": k})`` sets the world to task step k's start
(1: folded, default; 2..4 as the per-state schedule's set-ups).
``reset(seed=...)`` reseeds the world's generators, so two resets with one
seed give the same episode. Needs the ``[baselines]`` extra (gymnasium).
"""

from __future__ import annotations

from typing import Any

import gymnasium
import numpy as np

from bagbot import task
from bagbot.action_cap import check_before_world, check_with_world
from bagbot.config import RunConfig
from bagbot.pipeline import EXECUTED, INFEASIBLE, Loop
from bagbot.run_parts import (
    action_space,
    infeasible_reward,
    make_world,
    reward_scales,
    set_up_step,
)
from learners.baselines import encoding
from plugins.actions import ActionSpace
from plugins.errors import InvalidValueError
from plugins.observation import Observation


class BaggingEnv(gymnasium.Env):
    """The bagging task as a gymnasium environment (see module docstring)."""

    metadata = {"render_modes": []}

    def __init__(
        self,
        config: RunConfig | None = None,
        plugins: Any = None,
        world: Any = None,
    ) -> None:
        """Build the loop on ``world`` (default: the configured world, seeded by the run seed)."""
        super().__init__()
        self.config = config if config is not None else RunConfig()
        who = f"the gym environment's Discrete({encoding.N_ACTIONS})"
        check_before_world(self.config, encoding.N_ACTIONS, who)
        self.world = (
            world
            if world is not None
            else make_world(self.config, self.config.train.seed, plugins)
        )
        self.loop = Loop(self.config, self.world)
        check_with_world(
            self.config,
            self.loop.observer,
            encoding.N_ACTIONS,
            who,
            self.world if world is None else None,
        )
        self.scales = reward_scales(self.world)
        self.observation_space = gymnasium.spaces.Box(
            encoding.LOW,
            encoding.HIGH,
            shape=(encoding.observation_size(),),
            dtype=np.float32,
        )
        self.action_space = gymnasium.spaces.Discrete(encoding.N_ACTIONS)
        self._obs: Observation | None = None
        self._space: ActionSpace | None = None
        self._actions = 0

    # ------------------------------------------------------------ gymnasium API

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        """Set the world to a task step's start (``options["start_step"]``, default 1)."""
        super().reset(seed=seed)
        start = (options or {}).get("start_step", 1)
        if start not in task.STEP_START_STATE:
            raise InvalidValueError(
                "start_step", start, f"one of {sorted(task.STEP_START_STATE)}"
            )
        self.world.reset(seed=None if seed is None else int(seed), start_step=start)
        obs = self.loop.observe()
        if obs.state != task.STEP_START_STATE[start] or action_space(obs) is None:
            obs, _ = set_up_step(self.world, self.loop, start)
        self._set(obs)
        self._actions = 0
        return self._encoded(), self._info(status="reset")

    def step(self, action: Any) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        """Plan and execute ``action`` in the current state; observe; Eq. 6's reward."""
        if self._obs is None:
            raise InvalidValueError("step", "before reset", "reset() first")
        if not self.action_space.contains(action):
            raise InvalidValueError(
                "action", action, f"an integer in [0, {encoding.N_ACTIONS - 1}]"
            )
        index, obs, space = int(action), self._obs, self._space
        self._actions += 1
        cap = self._actions >= self.config.train.max_actions_per_episode
        if space is None:  # no pose points in the frame: nothing can be done
            self._set(self.loop.observe())
            return self._encoded(), 0.0, False, True, self._info("unobservable")
        if index >= space.size:
            return (
                self._encoded(),
                float(infeasible_reward(self.config, obs.state)),
                False,
                cap,
                self._info(INFEASIBLE, success=False),
            )
        result = self.loop.act(space.action(index, obs))
        if result.status == INFEASIBLE:
            reward = float(infeasible_reward(self.config, obs.state))
            return self._encoded(), reward, False, cap, self._info(INFEASIBLE, False)
        if result.status != EXECUTED:  # execution failed: a new set-up is needed
            self._set(self.loop.observe())
            return self._encoded(), 0.0, False, True, self._info(result.status)
        next_obs = self.loop.observe()
        reward = float(task.reward(obs, next_obs, self.scales, self.config.task))
        success = task.step_succeeded(obs.state, next_obs.state)
        self._set(next_obs)
        terminated = next_obs.state.is_terminal
        return (
            self._encoded(),
            reward,
            terminated,
            cap and not terminated,
            self._info(EXECUTED, success),
        )

    def action_masks(self) -> np.ndarray:
        """(81,) bool: the indices of the current action space (sb3-contrib's name).

        A frame without pose points has no actions; every index is then
        allowed (each one only re-observes and truncates), so a masked
        distribution stays defined.
        """
        if self._obs is not None and self._space is None:
            return np.ones(encoding.N_ACTIONS, dtype=bool)
        return encoding.action_mask(self._space)

    def close(self) -> None:
        """Release the world (the real cell's camera, arm and gripper)."""
        close = getattr(self.world, "close", None)
        if callable(close):
            close()

    # ------------------------------------------------------------ helpers

    def _set(self, obs: Observation) -> None:
        self._obs, self._space = obs, action_space(obs)

    def _encoded(self) -> np.ndarray:
        assert self._obs is not None
        return encoding.encode(self._obs.state, self._space)

    def _info(self, status: str, success: bool | None = None) -> dict[str, Any]:
        assert self._obs is not None
        info: dict[str, Any] = {
            "status": status,
            "state": self._obs.state.label,
            "action_mask": self.action_masks(),
        }
        if success is not None:
            info["success"] = bool(success)
        return info
