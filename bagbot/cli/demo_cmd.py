"""``bagbot demo``: the README's main job, a short run of the paper's experiments on the sim bag.

Trains Pi-learning ("Ours") for 100, 50, 30 and 10 steps per state,
Q-learning, dueling DQN, A2C and MaskablePPO for 100 (the deep baselines
when the ``[baselines]`` extra is installed) on the simulated Bag 1 (rendered RGB-D frames, the perception
pipeline, the motion planner and the dry-run arm, as in a real run), then
evaluates each learner (10 attempts per step, from step 1, from step 2) and
Ours(100) on Bags 1-3, prints Tables 2-5 with the paper's real-robot figures
beside them, the estimated robot time, and writes the Fig. 6 learning curves
(PNG) and a JSON summary. One seed, about a minute on two cores; the
full matrix over several seeds is ``bagbot experiment paper``.

``bagbot demo --toy`` runs the learners alone on the toy stand-in
``bagbot.toy`` instead (see ``bagbot.cli.demo_toy``); the toy's flags
``--learner``, ``--steps-per-state`` and ``--runs`` need ``--toy`` (without it
they are an error naming the flag, never a silent switch to the toy).
"""

from __future__ import annotations

import argparse
from pathlib import Path

from bagbot import experiments, report
from bagbot.cli.checks import MAX_SEED, check_output_dir, comma_ints, flag_int
from bagbot.cli.experiment_cmd import report_stopped, write_outputs
from bagbot.cli.run_options import print_json, quiet_refused_plans
from bagbot.cli.train_cmd import EXIT_STOPPED
from plugins.errors import ConfigError

#: The deep baselines of the demo's table (run when the [baselines] extra is installed).
DEEP_BASELINES = ("dqn", "a2c", "maskable-ppo")

#: The toy stand-in's flags (attribute, flag): valid only with --toy.
TOY_FLAGS = (
    ("learner", "--learner"),
    ("steps_per_state", "--steps-per-state"),
    ("runs", "--runs"),
)


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    """Register ``bagbot demo``."""
    parser = subparsers.add_parser(
        "demo",
        help="short training + evaluation on the sim bag; prints Tables 2-5, writes Fig. 6",
        description=__doc__.splitlines()[0] if __doc__ else None,
    )
    parser.add_argument(
        "--budgets",
        default="100,50,30,10",
        help="Ours training steps per state (default 100,50,30,10)",
    )
    parser.add_argument("--seed", type=int, default=0, help="seed (default 0)")
    parser.add_argument(
        "--jobs", type=int, default=2, help="worker processes (default 2)"
    )
    parser.add_argument(
        "--planning", choices=("full", "skip"), default="full", help="sim planning mode"
    )
    parser.add_argument(
        "--out", default="results/demo", help="output directory (default results/demo)"
    )
    parser.add_argument(
        "--json", action="store_true", help="print machine-readable JSON only"
    )
    toy = parser.add_argument_group(
        "toy stand-in",
        "--toy runs the learners alone on bagbot.toy (seconds, no sim world); "
        "the other flags here need --toy",
    )
    toy.add_argument("--toy", action="store_true", help="run the toy stand-in")
    toy.add_argument(
        "--learner", action="append", metavar="NAME", help="toy: a learner (repeatable)"
    )
    toy.add_argument(
        "--steps-per-state", type=int, metavar="N", help="toy: training steps per state"
    )
    toy.add_argument(
        "--runs", type=int, help="toy: training runs averaged per learner (default 5)"
    )
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Run the short matrix and print the tables (or the toy stand-in)."""
    given = [flag for name, flag in TOY_FLAGS if getattr(args, name) is not None]
    if given and not args.toy:
        raise ConfigError(
            given[0],
            "is a flag of the toy stand-in: add --toy (bagbot demo --toy "
            f"{given[0]} ...), or drop it to run the sim-world demo",
        )
    if args.toy:
        from bagbot.cli.demo_toy import run_toy

        toy_args = argparse.Namespace(
            learner=args.learner,
            steps_per_state=100
            if args.steps_per_state is None
            else args.steps_per_state,
            runs=5 if args.runs is None else args.runs,
            seed=args.seed,
            json=args.json,
        )
        return run_toy(toy_args)
    quiet_refused_plans(args)
    budgets = comma_ints("--budgets", args.budgets)
    rows = [experiments.Row("pi-learning", b) for b in sorted(budgets, reverse=True)]
    rows.append(experiments.Row("q-learning", max(budgets)))
    # The paper's deep baselines (and MaskablePPO) at the largest budget; without
    # the [baselines] extra their rows name the install command.
    rows += [experiments.Row(name, max(budgets)) for name in DEEP_BASELINES]
    # The shared matrix runner reads these like `experiment`'s flags.
    matrix_args = argparse.Namespace(
        config=None,
        world=None,
        bag="bag1",
        seed=None,
        planning=args.planning,
        observer="perception",
        attempts=None,
        seeds=1,
        jobs=args.jobs,
        json=args.json,
    )
    flag_int("--seed", args.seed, 0, MAX_SEED)
    flag_int("--jobs", args.jobs, 1, 1024)
    check_output_dir("--out", args.out)
    summary = _run_seeded(matrix_args, rows, args.seed)
    files = write_outputs(summary, Path(args.out))
    if args.json:
        print_json(
            {
                "files": files,
                "settings": summary["settings"],
                "bags": summary["bags"],
                "unavailable": summary["unavailable"],
                "stopped": summary["stopped"],
                "rows": {
                    k: {kk: vv for kk, vv in v.items() if kk != "curves"}
                    for k, v in summary["rows"].items()
                },
            }
        )
        return EXIT_STOPPED if summary["stopped"] else 0
    s = summary["settings"]
    print(
        "bagbot demo: Pi-learning (Ours), Q-learning and the deep baselines on the simulated Bag 1 - rendered RGB-D, "
        f"perception, motion planning and a dry-run arm (planning={s['planning']}), seed {args.seed}, "
        f"{s['attempts']} attempts per evaluation, {s['wall_s']:.0f} s.\n"
        "Sim figures first, the paper's real-robot figures in brackets.\n"
    )
    print(report.all_tables(summary))
    print(f"\nwrote {files['summary']} and {files['figure']}")
    print(
        "the full matrix over several seeds: bagbot experiment paper --seeds 5 --jobs 2"
    )
    # a run that max_failed_in_a_row stopped is not in the tables: said, exit 2
    return report_stopped(summary)


def _run_seeded(
    matrix_args: argparse.Namespace, rows: list[experiments.Row], seed: int
) -> dict:
    """Run the rows with one seed (``seed``)."""
    from bagbot.cli.run_options import config_from_args, interactive, progress_bar

    config = config_from_args(matrix_args)
    with progress_bar(interactive(matrix_args), len(rows), "demo") as update:
        return experiments.run_paper(
            config,
            [seed],
            rows,
            ("bag1", "bag2", "bag3"),
            matrix_args.jobs,
            lambda run, k, n: update(
                advance=1, info=f"{run['learner']}({run['steps_per_state']}) done"
            ),
        )
