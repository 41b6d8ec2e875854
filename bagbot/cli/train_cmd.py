"""``bagbot train``: train a learner on a world, in a resumable run directory.

Examples::

    bagbot train --learner pi-learning --steps-per-state 100 --seed 3 --run-dir runs/ours100
    bagbot train --resume runs/ours100        # after a crash or Ctrl-C
    bagbot train --config run.toml --json
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path
from typing import Any

from bagbot import runner
from bagbot.cli.run_options import (
    add_run_options,
    config_from_args,
    interactive,
    print_json,
    progress_bar,
    quiet_refused_plans,
    robot_time_text,
)
from plugins.errors import ConfigError


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    """Register ``bagbot train``."""
    parser = subparsers.add_parser(
        "train", help="train a learner (resumable run directory)"
    )
    add_run_options(parser)
    parser.add_argument(
        "--run-dir",
        metavar="DIR",
        help="new run directory (default: runs/<time>-<learner>)",
    )
    parser.add_argument(
        "--resume", metavar="DIR", help="continue the run in DIR where it stopped"
    )
    parser.add_argument(
        "--human-gate",
        action="store_true",
        help='ask "valid step? [y/n]" before each update (real runs)',
    )
    parser.add_argument(
        "--evaluate",
        action="store_true",
        help="evaluate the trained learner at the end",
    )
    parser.set_defaults(func=run)


def ask_gate(record: dict[str, Any]) -> bool:
    """The authors' human check before each update: "valid step? [y/n]"."""
    obs = record.get("observation", {})
    nxt = record.get("next_observation", {})
    prompt = f"{obs.get('state')} -> {nxt.get('state')} reward {record.get('reward')}: valid step? [y/n] "
    while True:
        answer = input(prompt).strip().lower()
        if answer in ("y", "yes"):
            return True
        if answer in ("n", "no"):
            return False


def summary_lines(summary: dict[str, Any]) -> list[str]:
    """Human-readable training summary."""
    lines = [
        f"trained {summary['learner']} (N={summary['steps_per_state']}, seed {summary['seed']}): "
        f"{summary['steps']} steps, {summary['failed']} failed, {summary['rejected']} rejected, "
        f"{summary['infeasible']} infeasible plans",
        f"{'state':<6}{'steps':>6}{'mean reward':>13}{'success':>9}",
    ]
    for state, row in summary["per_state"].items():
        lines.append(
            f"{state:<6}{row['steps']:>6}{row['mean_reward']:>13.3f}{row['success_rate']:>9.2f}"
        )
    lines.append(f"total reward (sum of per-step means): {summary['total_reward']:.3f}")
    lines.append(robot_time_text(summary["robot_time_s"], summary["steps"]))
    return lines


def run(args: argparse.Namespace) -> int:
    """Train (or resume) and print the summary."""
    quiet_refused_plans(args)
    gate = ask_gate if args.human_gate else None
    show = interactive(args)
    if args.resume:
        if args.run_dir:
            raise ConfigError(
                "command line", "give either --resume DIR or --run-dir DIR, not both"
            )
        run_dir = Path(args.resume)
        config = runner.load_run_config(run_dir)
    else:
        config = config_from_args(args)
        if args.human_gate:
            config = config.replace(train={"human_gate": True})
        stamp = time.strftime("%Y%m%d-%H%M%S")
        run_dir = Path(
            args.run_dir
            or f"runs/{stamp}-{config.train.learner}-{config.train.steps_per_state}"
        )
    trainer_box: dict[str, Any] = {}
    with progress_bar(
        show and gate is None,
        4 * config.train.steps_per_state
        if config.train.schedule == "per-state"
        else config.train.episodes,
        "training",
    ) as update:

        def on_record(
            record: dict[str, Any], position: runner.Position, total: int
        ) -> None:
            info = f"{record['observation']['state']} {record.get('status')} reward {record.get('reward', '-')}"
            update(
                advance=1 if record.get("counted") else 0,
                info=info,
                description=f"training {record['observation']['state']}",
            )

        if args.resume:
            trainer = runner.resume(run_dir, gate=gate, progress=on_record)
        else:
            trainer = runner.train(config, run_dir, gate=gate, progress=on_record)
        trainer_box["t"] = trainer
    trainer = trainer_box["t"]
    summary = trainer.summary()
    summary["run_dir"] = str(run_dir)
    if args.evaluate:
        summary["evaluation"] = runner.evaluate(
            trainer.config, trainer.learner
        ).to_dict()
    if args.json:
        print_json(summary)
        return 0
    print("\n".join(summary_lines(summary)))
    if "evaluation" in summary:
        ev = summary["evaluation"]
        k = ev["attempts"]
        steps = "  ".join(f"step {s}: {v}/{k}" for s, v in ev["per_step"].items())
        froms = "  ".join(f"from step {s}: {v}/{k}" for s, v in ev["from_step"].items())
        print(f"evaluation: {steps}  {froms}")
    print(f"run directory: {run_dir}")
    return 0
