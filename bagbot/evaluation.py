"""Greedy evaluation of a trained learner (the paper's Tables 4-5).

K attempts per step (the world set to the step's start, one greedy action,
success if the step's goal state is reached), and K attempts from step 1 and
from step 2 (greedy actions until a terminal state; a step that does not
advance within ``eval.max_actions_per_step`` actions fails the attempt).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

from bagbot import task
from bagbot.action_cap import check_before_world, check_with_world, learner_cap
from bagbot.config import RunConfig
from bagbot.pipeline import EXECUTED, Loop
from bagbot.run_parts import (
    action_space,
    make_learner,
    make_world,
    reward_scales,
    robot_time_s,
    set_up_step,
)
from plugins.observation import Observation
from plugins.states import TaskState


@dataclass
class EvalResult:
    """Evaluation figures: successes per step and from steps 1 and 2."""

    attempts: int
    per_step: dict[int, int] = field(default_factory=dict)
    per_step_reward: dict[int, float] = field(default_factory=dict)
    from_step: dict[int, int] = field(default_factory=dict)
    robot_time_s: float = 0.0

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict."""
        return {
            "attempts": self.attempts,
            "per_step": {str(k): v for k, v in self.per_step.items()},
            "per_step_reward": {str(k): v for k, v in self.per_step_reward.items()},
            "from_step": {str(k): v for k, v in self.from_step.items()},
            "robot_time_s": self.robot_time_s,
        }


def _check_run_state(world: Any, state: dict[str, Any]) -> None:
    """The world's own check that it stands for the trained run's; closed on a refusal."""
    check = getattr(world, "check_run_state", None)
    if check is None:
        return
    try:
        check(state)
    except BaseException:
        world.close()
        raise


class Evaluator:
    """Greedy evaluation of a trained learner on a fresh world."""

    def __init__(
        self,
        config: RunConfig,
        learner: Any,
        plugins: Any = None,
        world: Any = None,
        on_attempt: Callable[[dict[str, Any]], None] | None = None,
        run_world_state: dict[str, Any] | None = None,
    ) -> None:
        """Build the world (unless given) and the loop; check the learner's action cap.

        ``run_world_state``: the trained run's saved world state (its
        checkpoint's), which a world with ``check_run_state`` checks it can
        stand for (the physics world: the same cell).
        """
        self.config = config
        self.learner = learner
        seed = config.train.seed + config.eval.seed_offset
        cap, who = learner_cap(learner), f"the learner {config.train.learner!r}"
        check_before_world(config, cap, who)
        self.world = world if world is not None else make_world(config, seed, plugins)
        if world is None and run_world_state is not None:
            _check_run_state(self.world, run_world_state)
        self.loop = Loop(config, self.world)
        check_with_world(
            config, self.loop.observer, cap, who, self.world if world is None else None
        )
        self.scales = reward_scales(self.world)
        self.on_attempt = on_attempt
        self.robot_time_s = 0.0

    def _greedy_step(self, obs: Observation) -> tuple[Observation, float, bool]:
        space = action_space(obs)
        if space is None:
            return obs, 0.0, False
        index = self.learner.greedy(obs.state, space)
        result = self.loop.act(space.action(index, obs))
        self.robot_time_s += robot_time_s(
            self.config, result.motion_s, result.gripper_events
        )
        if result.status != EXECUTED:
            return obs, task.minimum_reward(obs.state, self.config.task), False
        nxt = self.loop.observe()
        return nxt, task.reward(obs, nxt, self.scales, self.config.task), True

    def _report(self, kind: str, step: int, attempt: int, success: bool) -> None:
        """Tell the caller (progress bars) how an attempt ended."""
        if self.on_attempt:
            self.on_attempt(
                {"kind": kind, "step": step, "attempt": attempt, "success": success}
            )

    def _start(self, step: int) -> Observation:
        return set_up_step(self.world, self.loop, step)[0]

    def per_step(self, step: int) -> tuple[int, float]:
        """Successes of K single-action attempts at ``step``, and their mean reward."""
        wins, rewards = 0, []
        goal = task.STEP_GOAL_STATE[step]
        for attempt in range(self.config.eval.attempts):
            obs = self._start(step)
            ok = False
            for _ in range(self.config.eval.max_actions_per_step):
                nxt, r, _executed = self._greedy_step(obs)
                rewards.append(r)
                if nxt.state == goal:
                    ok = True
                    break
                if nxt.state != obs.state:
                    break
                obs = nxt
            wins += ok
            self._report("per-step", step, attempt, ok)
        return wins, (sum(rewards) / len(rewards) if rewards else 0.0)

    def from_step(self, step: int) -> int:
        """Successes of K whole attempts from ``step`` to s4."""
        wins = 0
        for attempt in range(self.config.eval.attempts):
            obs = self._start(step)
            tries = 0
            while not obs.state.is_terminal:
                nxt, _r, _executed = self._greedy_step(obs)
                if nxt.state == obs.state:
                    tries += 1
                    if tries >= self.config.eval.max_actions_per_step:
                        break
                else:
                    tries = 0
                    if int(nxt.state) < int(obs.state) and not nxt.state.is_terminal:
                        break  # fell back a step: the attempt failed
                obs = nxt
            ok = obs.state == TaskState.SUCCESS
            wins += ok
            self._report("from-step", step, attempt, ok)
        return wins

    def run(
        self,
        steps: tuple[int, ...] = (1, 2, 3, 4),
        from_steps: tuple[int, ...] = (1, 2),
    ) -> EvalResult:
        """Every per-step and from-step evaluation."""
        self.loop.prepare()
        result = EvalResult(self.config.eval.attempts)
        for step in steps:
            result.per_step[step], result.per_step_reward[step] = self.per_step(step)
        for step in from_steps:
            result.from_step[step] = self.from_step(step)
        result.robot_time_s = self.robot_time_s
        return result


def evaluate(
    config: RunConfig, learner: Any, plugins: Any = None, **kwargs: Any
) -> EvalResult:
    """Evaluate a copy of ``learner`` greedily (the original's generator is untouched)."""
    copy = make_learner(config, plugins)
    copy.load_state_dict(learner.state_dict())
    return Evaluator(config, copy, plugins, **kwargs).run()
