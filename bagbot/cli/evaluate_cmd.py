"""``bagbot evaluate RUN_DIR``: greedy evaluation of a trained learner (Tables 4-5).

K attempts per step, and K from step 1 and from step 2, on the run's world
(or another bag with ``--bag``).
"""

from __future__ import annotations

import argparse
import logging
from pathlib import Path
from typing import Any

from bagbot import evaluation
from bagbot.checkpoint import load_checkpoint
from bagbot.cli.run_options import (
    add_real_options,
    add_run_options,
    apply_flags,
    interactive,
    learner_params,
    print_json,
    progress_bar,
    quiet_refused_plans,
    real_changes,
)
from bagbot.registry import default_plugins
from bagbot.run_dir import LEARNER_NAME, check_directory, load_run_config
from bagbot.run_lock import RunLock
from learners.persistence import from_document, load_learner
from plugins.checks import json_loads
from plugins.errors import StateFileError

log = logging.getLogger(__name__)


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    """Register ``bagbot evaluate``."""
    parser = subparsers.add_parser(
        "evaluate", help="evaluate a trained learner (success per step)"
    )
    parser.add_argument(
        "run_dir", metavar="RUN_DIR", help="a finished run directory (bagbot train)"
    )
    add_run_options(parser, training=False, config_file=False)
    add_real_options(parser)
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Lock the run directory, load its config and learner, evaluate, print."""
    run_dir = Path(args.run_dir)
    check_directory(run_dir)
    load_run_config(run_dir)  # a run, before any lock file is made in it
    # Held while evaluating: no training may write the run meanwhile.
    lock = RunLock(run_dir, "evaluate").acquire(read_only=True)
    try:
        return _evaluate(args, run_dir)
    finally:
        lock.release(remove=True)  # a lock file made for this evaluation goes again


def _evaluate(args: argparse.Namespace, run_dir: Path) -> int:
    """Evaluate the run's learner (the lock is held)."""
    quiet_refused_plans(args)
    config = load_run_config(run_dir)
    learner_path = run_dir / LEARNER_NAME
    if not learner_path.exists():
        raise StateFileError(
            str(learner_path),
            "missing: the run has not finished (bagbot train --resume it)",
        )
    changes = {
        "sim": {"bag": args.bag, "planning": args.planning, "observer": args.observer},
        "eval": {"attempts": args.attempts},
        "train": {"seed": args.seed},
        # --yes and --accept-table-mismatch are never inherited from the
        # training run: say them again.
        "real": {
            **real_changes(args),
            "yes": bool(args.yes),
            "accept_table_mismatch": bool(args.accept_table_mismatch),
        },
    }
    if args.world:
        changes["world"] = args.world
    config = apply_flags(config, changes, args)
    learner = _load_learner(learner_path, args.learner_param)
    run_world_state = run_world_state_for(run_dir, config)
    total = config.eval.attempts * 6
    with progress_bar(interactive(args), total, "evaluating") as update:
        result = evaluation.evaluate(
            config,
            learner,
            on_attempt=lambda a: update(
                advance=1,
                info=f"{a['kind']} {a['step']}: {'ok' if a['success'] else 'fail'}",
            ),
            run_world_state=run_world_state,
        )
    data = {"run_dir": str(run_dir), "bag": config.sim.bag, **result.to_dict()}
    if args.json:
        print_json(data)
        return 0
    k = result.attempts
    print(
        f"evaluation of {run_dir} on {config.world} ({config.sim.bag}), {k} attempts each"
    )
    print("  ".join(f"step {s}: {v}/{k}" for s, v in result.per_step.items()))
    print("  ".join(f"from step {s}: {v}/{k}" for s, v in result.from_step.items()))
    return 0


def run_world_state_for(run_dir: Path, config: Any) -> dict[str, Any] | None:
    """The run's saved world state, for ``config``'s world to check it is the run's (its cell).

    None when ``config`` names another world than the run's (``--world``: the
    user's choice), or (logged) when the run has no readable checkpoint.
    """
    if config.world != load_run_config(run_dir).world:
        return None
    try:
        state = load_checkpoint(run_dir).get("world")
    except StateFileError as exc:
        log.warning("the run's world is not checked against this one: %s", exc)
        return None
    if not isinstance(state, dict):
        log.warning(
            "the run's world is not checked against this one: its checkpoint's "
            "world state is %r, expected a table",
            state,
        )
        return None
    return state


def _load_learner(path: Path, given: list[str] | None) -> Any:
    """The run's saved learner, its hyperparameters changed by ``--learner-param``."""
    registry = default_plugins().learners
    if not given:
        return load_learner(path, registry)
    try:
        document = json_loads(path.read_bytes())
    except (OSError, ValueError) as exc:
        raise StateFileError(str(path), f"not a readable learner file ({exc})") from exc
    if isinstance(document, dict) and isinstance(document.get("hyperparameters"), dict):
        document["hyperparameters"] = learner_params(given, document["hyperparameters"])
    return from_document(document, registry, str(path))
