"""The paper's deep baselines as learners: dueling DQN, A2C, and MaskablePPO beyond the paper.

They run stable-baselines3 (and sb3-contrib) models one step at a time under
the project's loop, and need the optional ``[baselines]`` extra (torch,
stable-baselines3, sb3-contrib, gymnasium). This module imports none of
them: :func:`factory` builds registry factories that check the extra when
called, so ``bagbot learners list`` shows the baselines either way and
``bagbot train --learner dqn`` without the extra names the install command.
"""

from __future__ import annotations

import importlib
import importlib.util
from collections.abc import Callable
from typing import Any

from learners.baselines.encoding import N_ACTIONS
from learners.baselines.settings import (
    A2cSettings,
    BaselineSettings,
    DqnSettings,
    MaskablePpoSettings,
)
from learners.errors import MissingExtraError

#: The extra and what it installs (module names as imported).
EXTRA = "baselines"
EXTRA_MODULES = ("torch", "stable_baselines3", "sb3_contrib", "gymnasium")
#: The command that installs it, from a checkout of the project.
INSTALL_COMMAND = "pip install -e '.[baselines]'"

#: Registry name -> (module, class, settings class, description).
BASELINES: dict[str, tuple[str, str, type[BaselineSettings], str]] = {
    "dqn": (
        "learners.baselines.dqn",
        "DqnLearner",
        DqnSettings,
        "dueling DQN (the paper's baseline) on stable-baselines3, per-state epsilon",
    ),
    "a2c": (
        "learners.baselines.a2c",
        "A2cLearner",
        A2cSettings,
        "A2C (the paper's baseline) on stable-baselines3",
    ),
    "maskable-ppo": (
        "learners.baselines.maskable_ppo",
        "MaskablePpoLearner",
        MaskablePpoSettings,
        "MaskablePPO (sb3-contrib) with the action space's mask; beyond the paper",
    ),
}


def missing_modules() -> list[str]:
    """The extra's modules that cannot be imported here (empty when it is installed)."""
    return [m for m in EXTRA_MODULES if importlib.util.find_spec(m) is None]


def unavailable() -> str | None:
    """Why the baselines cannot run here (the install command), or None when they can."""
    missing = missing_modules()
    if not missing:
        return None
    return f"needs the [{EXTRA}] extra: {INSTALL_COMMAND}"


def factory(name: str) -> Callable[..., Any]:
    """The registry factory of baseline ``name``; it raises MissingExtraError without the extra."""
    module, cls_name, settings_class, _ = BASELINES[name]

    def make(**kwargs: Any) -> Any:
        missing = missing_modules()
        if missing:
            raise MissingExtraError(
                f"learner {name!r}", EXTRA, missing, INSTALL_COMMAND
            )
        cls = getattr(importlib.import_module(module), cls_name)
        return cls(**kwargs)

    make.name = name  # type: ignore[attr-defined]
    make.settings_class = settings_class  # type: ignore[attr-defined]
    make.unavailable = unavailable  # type: ignore[attr-defined]
    # read before any learner is built (bagbot.action_cap): the networks' Discrete(81)
    make.max_actions = N_ACTIONS  # type: ignore[attr-defined]
    make.__doc__ = f"Build the {name} learner (needs the [{EXTRA}] extra)."
    return make
