"""The parts every run is made of: learner, world, action space, reward scales, robot time.

Shared by training (:mod:`bagbot.training`) and evaluation
(:mod:`bagbot.evaluation`), so both build and set up a world the same way.
"""

from __future__ import annotations

import inspect
import logging
from collections.abc import Callable
from typing import TYPE_CHECKING, Any

from bagbot import task
from bagbot.config import RunConfig
from bagbot.world import World
from plugins.actions import ActionSpace
from plugins.errors import BagbotError, PluginError
from plugins.learner import Learner
from plugins.manager import PluginSet
from plugins.observation import Observation
from plugins.states import TaskState

if TYPE_CHECKING:
    from bagbot.pipeline import Loop

log = logging.getLogger(__name__)

#: World set-ups tried before accepting a state perception did not expect.
SETUP_TRIES = 5

#: The human gate: shown a step record, True keeps the step for learning.
Gate = Callable[[dict[str, Any]], bool]


def make_learner(config: RunConfig, plugins: PluginSet | None = None) -> Learner:
    """The configured learner, seeded from the run seed."""
    from bagbot.registry import default_plugins

    plugins = plugins or default_plugins()
    factory = plugins.learners.get(config.train.learner)
    kwargs: dict[str, Any] = {"seed": config.train.seed}
    fields = getattr(getattr(factory, "settings_class", None), "field_names", None)
    if fields is not None and "steps_per_state" in fields():
        kwargs["steps_per_state"] = config.train.steps_per_state
    kwargs.update(config.train.learner_params)
    learner = plugins.learners.create(config.train.learner, **kwargs)
    if not isinstance(
        learner, Learner
    ):  # the Protocol's members, as check_learner asks
        missing = [name for name in LEARNER_MEMBERS if not hasattr(learner, name)]
        # before a run directory is made or a step is taken
        raise PluginError(
            plugins.learners.entry(config.train.learner).provider,
            f"learner {config.train.learner!r} made a {type(learner).__name__}, "
            f"which lacks the Learner member(s) {', '.join(missing)} "
            f"(plugins.learner.Learner: {', '.join(LEARNER_MEMBERS)})",
        )
    return learner


#: What every learner has (:class:`plugins.learner.Learner`): a name and five methods.
LEARNER_MEMBERS = (
    "name",
    "select",
    "greedy",
    "update",
    "state_dict",
    "load_state_dict",
)


def make_world(config: RunConfig, seed: int, plugins: PluginSet | None = None) -> World:
    """The configured world from the registry: ``factory(config=, seed=, plugins=)``.

    The factory is handed the plugin set the run uses (the real cell builds
    its camera, arm and gripper from it), so no factory reaches for a global
    one; a factory that names no ``plugins`` parameter (and takes no
    ``**kwargs``) is called without it.
    """
    from bagbot.registry import default_plugins

    plugins = plugins or default_plugins()
    factory = plugins.worlds.get(config.world)
    kwargs: dict[str, Any] = {"config": config, "seed": seed}
    if _takes(factory, "plugins"):
        kwargs["plugins"] = plugins
    return plugins.worlds.create(config.world, **kwargs)


def _takes(factory: Callable[..., Any], name: str) -> bool:
    """True if ``factory`` has a parameter ``name`` or takes ``**kwargs``."""
    try:
        params = inspect.signature(factory).parameters
    except (TypeError, ValueError):  # no signature to read
        return False
    return name in params or any(p.kind is p.VAR_KEYWORD for p in params.values())


def robot_time_s(
    config: RunConfig, motion_s: float, gripper_events: int, observations: int = 2
) -> float:
    """Estimated robot time of one step: motion + perception + gripper + settling."""
    t = config.timing
    return (
        motion_s
        + observations * t.perception_overhead_s
        + gripper_events * t.gripper_overhead_s
        + t.settle_overhead_s
    )


def action_space(obs: Observation) -> ActionSpace | None:
    """The observation's action space, or None when nothing can be done (terminal, no points)."""
    if obs.state.is_terminal or not obs.primary_points or not obs.complementary_points:
        return None
    return ActionSpace.for_observation(obs)


def infeasible_reward(config: RunConfig, state: TaskState) -> float:
    """The reward of a step whose plan was refused (nothing moved).

    s3: the state's minimum reward (Eq. 6's failure value); s0..s2:
    ``train.infeasible_reward_s0_s2``.
    """
    if state == TaskState.OBJECT_IN_OPENING:
        return task.minimum_reward(state, config.task)
    return config.train.infeasible_reward_s0_s2


def reward_scales(world: Any) -> task.RewardScales:
    """Eq. 6's maxima from the world's bag profile, m^2 on the table plane."""
    p = world.profile
    return task.RewardScales(p.bag_area_max_m2, p.opening_area_max_m2)


def _try_reset(world: Any, start_step: int, tries: int) -> bool:
    """``world.reset``; False (logged) after an error marked ``set_up_again`` short of the last try.

    Such an error (the physics world's
    :class:`~bagbot.physics.errors.PhysicsDivergedError`) is one that a new
    set-up may cure; any other, and the last try's, is raised.
    """
    try:
        world.reset(start_step=start_step)
    except BagbotError as exc:
        if not getattr(exc, "set_up_again", False) or tries == SETUP_TRIES:
            raise
        log.warning("set-up %d of step %d failed: %s", tries, start_step, exc)
        return False
    return True


def reset_world(world: Any, start_step: int) -> int:
    """``world.reset(start_step=...)``, again after an error marked ``set_up_again``; the tries used.

    The episodes schedule's set-up (the per-state one counts such an error
    among its :func:`set_up_step` tries). The last of :data:`SETUP_TRIES` is raised.
    """
    for tries in range(1, SETUP_TRIES + 1):
        if _try_reset(world, start_step, tries):
            return tries
    raise AssertionError("unreachable: the last try returns or raises")


def set_up_step(
    world: Any,
    loop: Loop,
    start_step: int,
    timings: dict[str, float] | None = None,
) -> tuple[Observation, int]:
    """Set the world to task step ``start_step``'s start and observe it.

    Tries up to :data:`SETUP_TRIES` set-ups until perception sees the expected
    state with an action space; returns the last observation and the tries used.
    A set-up that raises an error marked ``set_up_again`` (the physics world's
    :class:`~bagbot.physics.errors.PhysicsDivergedError`) is a failed try too.
    """
    expected = task.STEP_START_STATE[start_step]
    obs = None
    for tries in range(1, SETUP_TRIES + 1):
        if not _try_reset(world, start_step, tries):
            continue  # a diverged set-up: a failed try
        obs = loop.observe(timings)
        if obs.state == expected and action_space(obs) is not None:
            return obs, tries
    assert obs is not None
    return obs, SETUP_TRIES
