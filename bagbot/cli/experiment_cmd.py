"""``bagbot experiment paper``: the paper's experiment matrix on the sim world.

Trains Ours(N) (Pi-learning), Q-learning at the same budgets, the three
bandits and the deep baselines (dueling DQN, A2C, MaskablePPO; with the
``[baselines]`` extra) over several seeds, evaluates them, prints Tables 2-5 with the
paper's real-robot figures beside, draws Fig. 6 and writes a JSON summary::

    bagbot experiment paper --seeds 5 --jobs 2 --out results/paper
    bagbot experiment paper --seeds 1 --budgets 10,30 --learners pi-learning   # quick
    bagbot experiment paper --seeds 20 --executor ray --address 10.0.0.5:6379  # a cluster
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

from bagbot import experiments, report, sweep
from bagbot.cli.checks import check_output_dir, comma_ints, comma_list, flag_int
from bagbot.cli.run_options import (
    add_run_options,
    config_from_args,
    interactive,
    print_json,
    progress_bar,
    quiet_refused_plans,
)
from bagbot.cli.train_cmd import EXIT_STOPPED


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    """Register ``bagbot experiment``."""
    parser = subparsers.add_parser(
        "experiment", help="run the paper's experiments on the sim world"
    )
    parser.add_argument(
        "name", choices=("paper",), help="which experiment (paper: Tables 2-5, Fig. 6)"
    )
    add_run_options(parser, training=False)
    parser.add_argument(
        "--seeds", type=int, default=3, help="number of seeds (0..N-1; default 3)"
    )
    parser.add_argument(
        "--budgets",
        default="100,50,30,10",
        help="training steps per state (default 100,50,30,10)",
    )
    parser.add_argument(
        "--learners",
        default=",".join(experiments.PAPER_LEARNERS),
        help="comma-separated learner names (all but pi-learning and q-learning run "
        "at the largest budget; dqn, a2c and maskable-ppo need the [baselines] extra)",
    )
    parser.add_argument(
        "--bags", default="bag1,bag2,bag3", help="bags of Table 5 ('' to skip)"
    )
    parser.add_argument(
        "--jobs",
        type=int,
        help="local: worker processes (default 1); ray without --address: "
        "CPUs of the single-node Ray it starts (default: all)",
    )
    parser.add_argument(
        "--executor",
        choices=sweep.EXECUTORS,
        default="local",
        help="where the seed x row tasks run: a local process pool (default) or "
        "Ray tasks of one CPU each (extra [cluster])",
    )
    parser.add_argument(
        "--address",
        help="--executor ray: the cluster, HOST:PORT of its head (ray start --head) "
        "or auto (default: start a single-node Ray here)",
    )
    parser.add_argument(
        "--out",
        default="results/paper",
        help="output directory (summary.json, fig6.png)",
    )
    parser.set_defaults(func=run)


def run_matrix(
    args: argparse.Namespace, rows: list[experiments.Row], bags: tuple[str, ...]
) -> dict[str, Any]:
    """Run the rows with a progress bar on a TTY."""
    flag_int("--seeds", args.seeds, 1, 10_000)
    flag_int("--jobs", args.jobs, 1, 1024)
    executor = sweep.make_executor(
        getattr(args, "executor", "local"), args.jobs, getattr(args, "address", None)
    )
    config = config_from_args(args)
    total = len(rows) * args.seeds
    with progress_bar(interactive(args), total, "experiment") as update:

        def done(run: dict[str, Any], k: int, n: int) -> None:
            who = f"{run['learner']}({run['steps_per_state']}) seed {run['seed']}"
            if "stopped" in run:
                info = f"{who}: stopped"
            else:
                ev = run["eval"]
                info = f"{who}: from step 1 {ev['from_step']['1']}/{ev['attempts']}"
            update(advance=1, info=info)

        return experiments.run_paper(
            config, range(args.seeds), rows, bags, on_done=done, executor=executor
        )


def write_outputs(summary: dict[str, Any], out: Path) -> dict[str, str]:
    """summary.json and the Fig. 6 PNG in ``out``."""
    out.mkdir(parents=True, exist_ok=True)
    json_path = out / "summary.json"
    json_path.write_text(json.dumps(summary, indent=2), encoding="utf-8")
    png = report.plot_curves(summary, out / "fig6_learning_curves.png")
    return {"summary": str(json_path), "figure": str(png)}


def run(args: argparse.Namespace) -> int:
    """Run the paper's matrix and report."""
    quiet_refused_plans(args)
    budgets = comma_ints("--budgets", args.budgets)
    learners = comma_list("--learners", args.learners)
    bags = comma_list("--bags", args.bags, empty_ok=True)
    check_output_dir("--out", args.out)
    rows = experiments.paper_rows(budgets, learners)
    summary = run_matrix(args, rows, bags)
    files = write_outputs(summary, Path(args.out))
    if args.json:
        print_json(
            {
                "files": files,
                "rows": {
                    k: {kk: vv for kk, vv in v.items() if kk != "curves"}
                    for k, v in summary["rows"].items()
                },
                "bags": summary["bags"],
                "unavailable": summary["unavailable"],
                "stopped": summary["stopped"],
                "settings": summary["settings"],
            }
        )
        return EXIT_STOPPED if summary["stopped"] else 0
    s = summary["settings"]
    print(
        f"bagbot experiment paper on the {s['world']} world: {len(s['seeds'])} seed(s), {s['attempts']} attempts, "
        f"planning={s['planning']}, observer={s['observer']} ({s['wall_s']:.0f} s)\n"
    )
    print(report.all_tables(summary))
    print(f"\nwrote {files['summary']} and {files['figure']}")
    return report_stopped(summary)


def report_stopped(summary: dict[str, Any]) -> int:
    """Name each stopped run on stderr (left out of the tables: said last); the exit code."""
    for message in summary["stopped"]:
        print(f"bagbot: error: {message}; not in the tables", file=sys.stderr)
    return EXIT_STOPPED if summary["stopped"] else 0
