"""``bagbot train``: train a learner on a world, in a resumable run directory.

Examples::

    bagbot train --learner pi-learning --steps-per-state 100 --seed 3 --run-dir runs/ours100
    bagbot train --resume runs/ours100        # after a crash or Ctrl-C
    bagbot train --config run.toml --json
    bagbot train --world real --camera realsense --driver lbr-ros2 --gripper robotiq
        --host 192.168.1.10 --gripper-port /dev/ttyUSB0 --cell cell.toml

On the real cell (``--world real``) the human gate ("valid step? [y/n]") is on
unless ``--no-human-gate``; every plan is also shown and confirmed before it
moves unless ``--yes``.
"""

from __future__ import annotations

import argparse
import shlex
import sys
import time
from pathlib import Path
from typing import Any

from bagbot import evaluation, training
from bagbot.cli.checks import flag_int
from bagbot.cli.interrupts import stopped_how
from bagbot.cli.run_options import (
    add_real_options,
    add_run_options,
    config_from_args,
    interactive,
    print_json,
    progress_bar,
    quiet_refused_plans,
    robot_time_text,
)
from bagbot.console import ask
from bagbot.resume import open_resume
from bagbot.run_dir import CONFIG_NAME, load_run_config
from bagbot.run_errors import RunStoppedError
from plugins.errors import BagbotError, FlagUsageError

#: Worlds on which the human gate is on unless ``--no-human-gate``.
GATED_WORLDS = ("real",)

#: Flags that set a field of the run's config, which a resumed run keeps: refused
#: with --resume (--yes, --accept-table-mismatch, --human-gate/--no-human-gate,
#: --max-records, --evaluate and --json steer the operator and the output, not the run).
RUN_FLAGS = (
    "config",
    "world",
    "bag",
    "seed",
    "planning",
    "observer",
    "attempts",
    "learner",
    "learner_param",
    "steps_per_state",
    "schedule",
    "episodes",
    "camera",
    "camera_file",
    "depth_file",
    "driver",
    "gripper",
    "host",
    "port",
    "gripper_port",
    "tunnel",
    "ca_file",
    "insecure",
    "cell",
)
#: A run stopped by failed executions exits as any project error does.
EXIT_STOPPED = 2


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    """Register ``bagbot train``."""
    parser = subparsers.add_parser(
        "train", help="train a learner (resumable run directory)"
    )
    add_run_options(parser)
    add_real_options(parser)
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
        action=argparse.BooleanOptionalAction,
        default=None,
        help='ask "valid step? [y/n]" before each update (default: on for --world real)',
    )
    parser.add_argument(
        "--max-records",
        type=int,
        metavar="N",
        help="stop after N step records (continue later with --resume)",
    )
    parser.add_argument(
        "--evaluate",
        action="store_true",
        help="evaluate the trained learner at the end",
    )
    parser.set_defaults(func=run)


class GateClosedError(BagbotError):
    """The human gate's input ended before an answer."""

    def __init__(self) -> None:
        super().__init__(
            "human gate: input ended before a y/n answer; the run stopped (resume it with --resume)"
        )


def ask_gate(record: dict[str, Any]) -> bool:
    """The authors' human check before each update: "valid step? [y/n]"."""
    obs = record.get("observation", {})
    nxt = record.get("next_observation", {})
    prompt = f"{obs.get('state')} -> {nxt.get('state')} reward {record.get('reward')}: valid step? [y/n] "
    while True:
        try:
            answer = ask(prompt).strip().lower()
        except EOFError:  # no operator: stop rather than guess
            raise GateClosedError() from None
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
    ]
    if summary["infeasible"]:
        lines.append(
            "  infeasible plan: the planner refused the chosen pair (a point out of reach or "
            "the workspace box, or a plan failing the safety check); nothing moved, and the "
            "learner was given [train] infeasible_reward_s0_s2 (s0-s2) or the carry-failure "
            "reward (s3) for it"
        )
    if summary["failed"] or summary["rejected"]:
        lines.append(
            "  failed: execution broke off (not learned from); rejected: refused at the "
            "human gate (not learned from)"
        )
    lines.append(f"{'state':<6}{'steps':>6}{'mean reward':>13}{'success':>9}")
    for state, row in summary["per_state"].items():
        lines.append(
            f"{state:<6}{row['steps']:>6}{row['mean_reward']:>13.3f}{row['success_rate']:>9.2f}"
        )
    lines.append(f"total reward (sum of per-step means): {summary['total_reward']:.3f}")
    lines.append(robot_time_text(summary["robot_time_s"], summary["steps"]))
    return lines


def _flag(dest: str) -> str:
    return "--" + dest.replace("_", "-")


def _check_paths(args: argparse.Namespace) -> None:
    """Refuse flags that a resumed run would ignore, by name (empty paths: checks.refuse_empty)."""
    if args.resume is None:
        return
    if args.run_dir is not None:
        raise FlagUsageError(
            "--run-dir",
            "cannot be given with --resume DIR (the run directory it resumes)",
        )
    given = [_flag(d) for d in RUN_FLAGS if getattr(args, d, None) is not None]
    if given:
        raise FlagUsageError(
            ", ".join(given),
            "cannot be given with --resume: a resumed run keeps its "
            "saved config (only --yes, --accept-table-mismatch, --human-gate/--no-human-gate, "
            "--max-records, --evaluate and --json may be given)",
        )


def resume_command(args: argparse.Namespace, run_dir: Path) -> str:
    """The exact command that continues this run."""
    words = ["bagbot", "train", "--resume", str(run_dir)]
    if args.yes:
        words.append("--yes")
    if getattr(args, "accept_table_mismatch", None):
        words.append("--accept-table-mismatch")
    if args.human_gate is not None:
        words.append("--human-gate" if args.human_gate else "--no-human-gate")
    return shlex.join(words)


def run(args: argparse.Namespace) -> int:
    """Train (or resume) and print the summary."""
    _check_paths(args)
    quiet_refused_plans(args)
    show = interactive(args)
    flag_int("--max-records", args.max_records, 1)
    if args.resume is not None:
        run_dir = Path(args.resume)
        config = load_run_config(run_dir, unfinished_ok=True)
        # --yes and --accept-table-mismatch are never carried over from the
        # killed run: say them again.
        config = config.replace(
            real={
                "yes": bool(args.yes),
                "accept_table_mismatch": bool(args.accept_table_mismatch),
            }
        )
        if args.human_gate is not None:
            config = config.replace(train={"human_gate": args.human_gate})
    else:
        config = config_from_args(args)
        gated = args.human_gate
        if gated is None:
            gated = config.world in GATED_WORLDS or config.train.human_gate
        config = config.replace(train={"human_gate": bool(gated)})
        stamp = time.strftime("%Y%m%d-%H%M%S")
        run_dir = Path(
            args.run_dir
            or f"runs/{stamp}-{config.train.learner}-{config.train.steps_per_state}"
        )
    try:
        trainer = _train(args, config, run_dir, show)
    except KeyboardInterrupt as exc:  # Ctrl-C or SIGTERM
        how, code = stopped_how(exc)
        if (run_dir / CONFIG_NAME).is_file():
            print(
                f"bagbot: {how}; continue with: {resume_command(args, run_dir)}",
                file=sys.stderr,
            )
        else:
            print(f"bagbot: {how} before the run directory was made", file=sys.stderr)
        return code
    except RunStoppedError as exc:  # the command last, so it can be pasted
        print(
            f"bagbot: error: {exc}; continue with: {resume_command(args, run_dir)}",
            file=sys.stderr,
        )
        return EXIT_STOPPED
    summary = trainer.summary()
    summary["run_dir"] = str(run_dir)
    if not summary["finished"]:  # --max-records stopped it: say so, and how to go on
        print(
            f"bagbot: stopped after {args.max_records} records (--max-records; "
            f"{summary['records']} in the run), the run unfinished; continue with: "
            f"{resume_command(args, run_dir)}",
            file=sys.stderr,
        )
    if args.evaluate:
        summary["evaluation"] = evaluation.evaluate(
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


def _train(
    args: argparse.Namespace, config: Any, run_dir: Path, show: bool
) -> training.Trainer:
    """Run (or resume) the training with the progress bar; return the trainer."""
    gate = ask_gate if config.train.human_gate else None
    if args.resume is not None:
        resumed = open_resume(run_dir, gate=gate, config=config)
        print(f"bagbot: {resumed.describe()}", file=sys.stderr)
        trainer = resumed.trainer
    else:
        from bagbot.experiments import check_world_configs

        # what the world refuses of a new run (a resumed one keeps its config)
        check_world_configs(config, ())
        trainer = training.Trainer(config, run_dir, gate=gate)
        trainer.open_run_dir(fresh=True)
    with progress_bar(
        show and gate is None,
        trainer.total_steps,
        "training",
    ) as update:

        def on_record(
            record: dict[str, Any], position: training.Position, total: int
        ) -> None:
            info = f"{record['observation']['state']} {record.get('status')} reward {record.get('reward', '-')}"
            update(
                advance=1 if record.get("counted") else 0,
                info=info,
                description=f"training {record['observation']['state']}",
            )

        trainer.progress = on_record
        trainer.run(args.max_records)
    return trainer
