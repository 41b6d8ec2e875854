"""bagbot-example-learner: registers the ``softmax`` learner with bagbot.

bagbot finds this module through the entry point ``example`` in the group
``bagbot`` (see pyproject.toml) and calls its hook implementations.
"""

from __future__ import annotations

from bagbot_example_learner.softmax import SoftmaxLearner
from plugins.hookspecs import Register, hookimpl

__all__ = ["SoftmaxLearner", "register_learners"]


@hookimpl
def register_learners(register: Register) -> None:
    """Provide the softmax learner under the name ``softmax``."""
    register(
        "softmax",
        SoftmaxLearner,
        description="softmax (Boltzmann) exploration over per-state sample means",
    )
