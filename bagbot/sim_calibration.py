"""Calibration of the sim world: Ours(100) on Bag 1, averaged over seeds.

The sim bag's hidden parameters (``bagbot.sim.bags.BAG1``) were set once so
that Pi-learning with 100 training steps per state, evaluated with 10
attempts per step and 10 from step 1 and from step 2, lands near the paper's
real-robot figures (Table 4, Ours(100): 7/10, 9/10, 9/10, 10/10; 6/10 from
step 1; 8/10 from step 2). No other row was tuned to. Run::

    python -m bagbot.sim_calibration --seeds 20 --planning full --jobs 2

It prints the averaged figures beside the paper's and writes JSON with
``--json``.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from typing import Any

from bagbot.config import RunConfig
from bagbot.interrupts import worker_signals

#: Ours(100) on Bag 1 in the paper (Table 4), successes out of 10.
PAPER_OURS_100 = {
    "per_step": {"1": 7, "2": 9, "3": 9, "4": 10},
    "from_step": {"1": 6, "2": 8},
}


def run_seed(args: tuple[int, str, str, int, str]) -> dict[str, Any]:
    """Train and evaluate one seed; returns the evaluation and training summary."""
    from bagbot import evaluation, training

    seed, planning, observer, steps, learner = args
    config = RunConfig().replace(
        sim={"bag": "bag1", "planning": planning, "observer": observer},
        train={"learner": learner, "steps_per_state": steps, "seed": seed},
    )
    trainer = training.Trainer(config)
    summary = trainer.run()
    result = evaluation.evaluate(config, trainer.learner)
    return {"seed": seed, "train": summary, "eval": result.to_dict()}


def calibrate(
    seeds: int = 20,
    planning: str = "full",
    observer: str = "perception",
    jobs: int = 1,
    steps: int = 100,
    learner: str = "pi-learning",
) -> dict[str, Any]:
    """Average the evaluation of ``seeds`` runs; ``jobs`` processes."""
    tasks = [(s, planning, observer, steps, learner) for s in range(seeds)]
    t0 = time.perf_counter()
    if jobs > 1:
        with ProcessPoolExecutor(max_workers=jobs, initializer=worker_signals) as pool:
            runs = list(pool.map(run_seed, tasks))
    else:
        runs = [run_seed(t) for t in tasks]
    attempts = runs[0]["eval"]["attempts"]
    mean: dict[str, dict[str, float]] = {"per_step": {}, "from_step": {}}
    for kind in mean:
        for key in runs[0]["eval"][kind]:
            mean[kind][key] = sum(r["eval"][kind][key] for r in runs) / len(runs)
    from bagbot.sim.bags import bag_dynamics

    return {
        "seeds": seeds,
        # what was calibrated, for the record: the hidden bag and the sensing
        "bag1": bag_dynamics("bag1").to_dict(),
        "sim": RunConfig().sim.to_dict(),
        "planning": planning,
        "observer": observer,
        "attempts": attempts,
        "mean": mean,
        "paper": PAPER_OURS_100,
        "wall_s": time.perf_counter() - t0,
        "runs": runs,
    }


def format_report(report: dict[str, Any]) -> str:
    """The averaged figures beside the paper's, as a small table."""
    k = report["attempts"]
    lines = [
        f"Calibration: Ours(100) on Bag 1, {report['seeds']} seeds, planning={report['planning']}, "
        f"observer={report['observer']} ({report['wall_s']:.0f} s)",
        f"{'figure':<18}{'sim (mean)':>12}{'paper':>8}",
    ]
    for kind, label in (("per_step", "step"), ("from_step", "from step")):
        for key, value in report["mean"][kind].items():
            lines.append(
                f"{label + ' ' + key:<18}{value:>9.2f}/{k}{report['paper'][kind][key]:>5}/10"
            )
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    """Command line of the calibration run."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=20)
    parser.add_argument("--planning", choices=("full", "skip"), default="full")
    parser.add_argument(
        "--observer", choices=("perception", "oracle"), default="perception"
    )
    parser.add_argument("--jobs", type=int, default=1)
    parser.add_argument("--json", metavar="FILE", help="write the full report as JSON")
    args = parser.parse_args(argv)
    report = calibrate(args.seeds, args.planning, args.observer, args.jobs)
    print(format_report(report))
    if args.json:
        with open(args.json, "w", encoding="utf-8") as fh:
            json.dump(report, fh, indent=2)
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
