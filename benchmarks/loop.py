"""Benchmark: one full training step on the sim world, and the estimated robot time per step.

A step is: set up the bag, render the RGB-D frame, perceive it, select an
action (Pi-learning), plan it (QP + TOPP-RA + plan check), run it on the
dry-run arm, render and perceive the result, reward, update, append the step
to the fsync'ed log and write the atomic checkpoint. Targets: median <= 100 ms
per step; estimated robot time per step <= 8.7 s at the default speed scaling
(the paper: about 26 s).

    .venv/bin/python benchmarks/loop.py [--steps-per-state 10] [--planning full]
"""

from __future__ import annotations

import argparse
import statistics
import sys
import tempfile
import time
from pathlib import Path

# benchmarks/motion.py and benchmarks/perception.py would shadow the packages.
sys.path[:] = [
    p for p in sys.path if Path(p or ".").resolve() != Path(__file__).parent.resolve()
]

from bagbot import training  # noqa: E402
from bagbot.cli.arg_types import count  # noqa: E402
from bagbot.config import RunConfig  # noqa: E402

TARGET_STEP_MS = 100.0
TARGET_ROBOT_S = 8.7


def _pct(values: list[float], q: float) -> float:
    ordered = sorted(values)
    return ordered[min(len(ordered) - 1, round(q * (len(ordered) - 1)))]


def main() -> int:
    """Run the benchmark and print one table."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps-per-state", type=count(1), default=10)
    parser.add_argument("--planning", choices=("full", "skip"), default="full")
    parser.add_argument("--seed", type=count(0), default=0)
    args = parser.parse_args()
    config = RunConfig().replace(
        sim={"planning": args.planning},
        train={"steps_per_state": args.steps_per_state, "seed": args.seed},
    )
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        trainer = training.Trainer(config, Path(tmp) / "run")
        trainer.open_run_dir(fresh=True)
        trainer.loop.prepare()
        setup_s = time.perf_counter() - t0
        records = []
        while not trainer.finished():
            records.append(trainer.step())
        trainer.steplog.close()  # type: ignore[union-attr]
    counted = [r for r in records if r.get("counted")]
    executed = [r for r in counted if r["status"] == "executed"]
    rows: list[tuple[str, list[float]]] = []
    for key in (
        "render_ms",
        "perceive_ms",
        "select_ms",
        "plan_ms",
        "execute_ms",
        "update_ms",
        "step_ms",
    ):
        values = [r["timings_ms"].get(key, 0.0) for r in executed]
        rows.append((key.replace("_ms", ""), values))
    bookkeeping = [
        r["timings_ms"]["step_ms"]
        - sum(v for k, v in r["timings_ms"].items() if k != "step_ms")
        for r in executed
    ]
    rows.insert(-1, ("log+checkpoint+reward", bookkeeping))
    all_steps = [r["timings_ms"]["step_ms"] for r in counted]
    robot = [r["robot_time_s"] for r in executed]
    motion = [r["motion_s"] for r in executed]

    print(
        f"bagbot loop benchmark: sim Bag 1, planning={args.planning}, {len(counted)} training steps "
        f"({len(executed)} executed, {len(counted) - len(executed)} infeasible), setup {setup_s:.2f} s"
    )
    print(f"{'part (executed steps)':<24}{'median ms':>11}{'p90 ms':>9}")
    for name, values in rows:
        if values:
            print(
                f"{name:<24}{statistics.median(values):>11.2f}{_pct(values, 0.9):>9.2f}"
            )
    med = statistics.median(all_steps)
    print(
        f"{'step, all counted':<24}{med:>11.2f}{_pct(all_steps, 0.9):>9.2f}   target <= {TARGET_STEP_MS:.0f} ms median: {'met' if med <= TARGET_STEP_MS else 'NOT met'}"
    )
    if robot:
        rmed = statistics.median(robot)
        print(
            f"{'robot time per step':<24}{rmed:>10.2f}s{_pct(robot, 0.9):>8.2f}s   "
            f"(motion median {statistics.median(motion):.2f} s + perception, gripper, settling overheads) "
            f"target <= {TARGET_ROBOT_S} s: {'met' if rmed <= TARGET_ROBOT_S else 'NOT met'}; paper about 26 s"
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
