"""A learner's cap on the actions of a state, checked against the run's grids before a run starts.

The deep baselines (and the gym environment) act in ``Discrete(81)``; a
``[perception]`` table may lay out more (``zeta = 4`` gives s0 16 x 9 = 144
actions). A learner, or its registry factory, declares the most it takes as
``max_actions``; a run whose grids give any state more is refused with a
:class:`~plugins.errors.ConfigError` naming the key to change, before a world
is built or a run directory written (the real cell would connect and activate
its gripper first). The check applies where frames are perceived: the sim
world's oracle observer lays out the default sizes whatever the table says.
"""

from __future__ import annotations

from typing import Any

from bagbot.config import RunConfig
from perception.settings import PerceptionSettings
from plugins.errors import ConfigError
from plugins.states import TaskState

#: The [perception] keys that size each state's action space: the primary ones first.
SIZE_KEYS: dict[TaskState, tuple[str, ...]] = {
    TaskState.FOLDED: ("zeta", "lift_heights_m"),
    TaskState.EXPANDED: ("edge_points", "drag_depth_fracs", "drag_lateral_fracs"),
    TaskState.OPENED: ("place_grid",),
    TaskState.OBJECT_IN_OPENING: ("s3_grid",),
}


def learner_cap(learner_or_factory: Any) -> int | None:
    """The ``max_actions`` a learner (or its registry factory) declares, or None (any)."""
    cap = getattr(learner_or_factory, "max_actions", None)
    return None if cap is None else int(cap)


def _fix(keys: tuple[str, ...], settings: PerceptionSettings) -> str:
    """The advice, e.g. 'lower perception.zeta or shorten perception.lift_heights_m'."""
    verbs = [
        f"{'shorten' if isinstance(getattr(settings, k), tuple) else 'lower'} perception.{k}"
        for k in keys
    ]
    return " or ".join(verbs)


def check_action_cap(
    config: RunConfig, observer: str, max_actions: int | None, who: str
) -> None:
    """ConfigError if ``observer`` perceives and a state's grids outgrow ``max_actions``.

    ``who`` names the taker in the message ("the learner 'dqn'"). The key
    named is the first of the state's size keys that differs from the
    default (the one the user changed), else its primary key.
    """
    if max_actions is None or observer != "perception":
        return
    settings, defaults = config.perception, PerceptionSettings()
    for state, (n_primary, n_complementary) in settings.action_sizes().items():
        n = n_primary * n_complementary
        if n <= max_actions:
            continue
        keys = SIZE_KEYS[state]
        changed = [k for k in keys if getattr(settings, k) != getattr(defaults, k)]
        raise ConfigError(
            "perception settings",
            f"{state.label} would have {n_primary} x {n_complementary} = {n} actions, "
            f"and {who} takes at most {max_actions} a state: "
            f"{_fix(keys, settings)}",
            key=f"perception.{(changed or keys)[0]}",
        )


def check_before_world(config: RunConfig, max_actions: int | None, who: str) -> None:
    """The check that needs no world: ``[sim] observer = "perception"`` perceives in every world."""
    if config.sim.observer == "perception":
        check_action_cap(config, "perception", max_actions, who)


def check_with_world(
    config: RunConfig, observer: str, max_actions: int | None, who: str, world: Any
) -> None:
    """The check on the built loop's observer; ``world`` (if given) is closed on a refusal."""
    try:
        check_action_cap(config, observer, max_actions, who)
    except ConfigError:
        if world is not None:
            world.close()
        raise
