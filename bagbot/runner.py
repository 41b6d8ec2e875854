"""Training and evaluation over the four steps of the bagging task: the public entry points.

The work is in one module per concept; this module keeps the names importable
from where they have always been:

- :mod:`bagbot.training`: the per-state or per-episode schedule, the step
  record, statuses (``failed``, ``rejected``, ``infeasible``) and checkpoints
  (:class:`Trainer`, :func:`train`).
- :mod:`bagbot.resume`: continue a killed run exactly (:func:`resume`).
- :mod:`bagbot.run_dir`: the run directory's files (``config.toml``,
  ``meta.json``, ``steps.jsonl``, ``checkpoint.json``, ``learner.json``,
  ``summary.json``) and :func:`load_run_config`.
- :mod:`bagbot.evaluation`: K greedy attempts per step and from steps 1 and 2
  (:class:`Evaluator`, :func:`evaluate`).
- :mod:`bagbot.run_parts`: what both build: learner, world, action space,
  reward scales, estimated robot time.
"""

from __future__ import annotations

from bagbot.evaluation import EvalResult, Evaluator, evaluate
from bagbot.resume import resume
from bagbot.run_dir import (
    CONFIG_NAME,
    LEARNER_NAME,
    META_NAME,
    SUMMARY_NAME,
    load_run_config,
)
from bagbot.run_parts import (
    SETUP_TRIES,
    Gate,
    make_learner,
    make_world,
    robot_time_s,
)
from bagbot.training import Position, Progress, Totals, Trainer, train

__all__ = [
    "CONFIG_NAME",
    "LEARNER_NAME",
    "META_NAME",
    "SETUP_TRIES",
    "SUMMARY_NAME",
    "EvalResult",
    "Evaluator",
    "Gate",
    "Position",
    "Progress",
    "Totals",
    "Trainer",
    "evaluate",
    "load_run_config",
    "make_learner",
    "make_world",
    "resume",
    "robot_time_s",
    "train",
]
