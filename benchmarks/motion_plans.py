"""Benchmark of primitive-pair plans: planning time per pair, the plan check alone,
and (``--random N``) N random plans, each returned plan judged by the independent
oracle (motion.oracle), with a count of the unsafe ones.

Run alone::

    .venv/bin/python benchmarks/motion_plans.py            # the timing table
    .venv/bin/python benchmarks/motion_plans.py --random 10000

``rows()`` returns (name, median_ms, p99_ms) rows for ``benchmarks/motion.py``.
A plan here is the whole pipeline: primitive moves, servoing the osqp
controller, TOPP-RA timing of every segment and the independent check.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from collections import Counter
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from bagbot.cli.arg_types import count
from motion.check import PlanChecker
from motion.controller import backend_names
from motion.errors import MotionError
from motion.oracle import Oracle
from motion.planner import Planner
from motion.robot_data import urdf_path
from plugins.errors import InvalidValueError

#: One representative request per pair of Phi (points on the default table).
PAIRS: tuple[tuple[str, dict], ...] = (
    ("grasp+lift", {"at_m": (0.55, 0.05, 0.02), "height_m": 0.25}),
    ("scratch+drag", {"at_m": (0.5, -0.1, 0.01), "to_m": (0.62, 0.1, 0.01)}),
    ("pick+place", {"at_m": (0.5, 0.2, 0.05), "to_m": (0.6, -0.1, 0.02)}),
    ("close+carry", {"at_m": (0.55, 0.0, 0.01), "to_m": (0.5, 0.0, 0.5)}),
)


def _stats(samples_s: list[float]) -> tuple[float, float]:
    ms = sorted(1e3 * s for s in samples_s)
    p99 = ms[min(len(ms) - 1, round(0.99 * (len(ms) - 1)))]
    return statistics.median(ms), p99


def rows(repeats: int = 15, backend: str = "osqp") -> list[tuple[str, float, float]]:
    """(name, median ms, p99 ms) of a full plan per pair and of the check alone."""
    planner = Planner(backend=backend)
    out: list[tuple[str, float, float]] = []
    all_plans: list[float] = []
    all_cpu: list[float] = []
    last = None
    for name, kw in PAIRS:
        first, second = name.split("+")
        times = []
        for _ in range(repeats):
            c0 = time.thread_time()
            t0 = time.perf_counter()
            last = planner.plan_primitive(first, complementary=second, **kw)
            times.append(time.perf_counter() - t0)
            all_cpu.append(time.thread_time() - c0)
        all_plans += times
        out.append((f"plan {name} ({backend})", *_stats(times)))
    out.append((f"plan, any pair ({backend})", *_stats(all_plans)))
    # the thread's own clock leaves out preemption by other processes
    out.append((f"plan, any pair ({backend}), CPU time", *_stats(all_cpu)))
    checker = PlanChecker(cell=planner.cell)
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        checker.check_plan(last, planner.joint_velocity_scale)
        times.append(time.perf_counter() - t0)
    out.append((f"plan check alone ({last.duration_s:.1f} s plan)", *_stats(times)))
    return out


def random_request(rng: np.random.Generator, planner: Planner) -> dict:
    """A random pair at random points: mostly inside the workspace, some outside,
    some below the table, and random start configurations near the home pose.
    """
    cell = planner.cell
    lo, hi = np.array(cell.workspace_min_m), np.array(cell.workspace_max_m)
    first, second = [
        ("grasp", "lift"),
        ("scratch", "drag"),
        ("pick", "place"),
        ("close", "carry"),
    ][rng.integers(4)]

    def point(low_z: float = 0.0, high_z: float = 0.12) -> tuple[float, float, float]:
        kind = rng.random()
        if kind < 0.8:  # on the table, inside the box
            p = np.array([*rng.uniform(lo[:2], hi[:2]), rng.uniform(low_z, high_z)])
        elif kind < 0.9:  # outside the box
            p = rng.uniform(lo - 0.3, hi + 0.3)
        else:  # below the table
            p = np.array([*rng.uniform(lo[:2], hi[:2]), rng.uniform(-0.1, -1e-4)])
        return tuple(float(v) for v in p)

    req: dict = {"primary": first, "complementary": second, "at_m": point()}
    if second == "lift":
        req["height_m"] = float(rng.uniform(-0.05, 0.45))
    elif second == "carry":
        req["to_m"] = point(0.2, 0.6)
    else:
        req["to_m"] = point()
    if rng.random() < 0.5:
        req["start_q"] = planner.model.home_q + rng.uniform(-0.25, 0.25, 7)
    return req


def random_plans(n: int, seed: int = 0) -> dict:
    """Plan ``n`` random requests; judge each returned plan with the independent oracle.

    The oracle (motion.oracle: pinocchio/coal geometry from the URDF at 1 ms)
    shares no code with the check that certified the plan.
    """
    planner = Planner()
    oracle = Oracle(urdf_path(), planner.cell)
    rng = np.random.default_rng(seed)
    outcomes: Counter[str] = Counter()
    violations = 0
    worst = float("inf")
    t0 = time.perf_counter()
    for _ in range(n):
        req = random_request(rng, planner)
        try:
            plan = planner.plan_primitive(**req)
        except (MotionError, InvalidValueError) as exc:
            outcomes[type(exc).__name__] += 1
            continue
        outcomes["feasible"] += 1
        if not plan.checked:
            violations += 1
        slack = oracle.worst_slack_m(plan)
        worst = min(worst, slack)
        violations += slack < 0.0
    return {
        "plans": n,
        "outcomes": dict(outcomes),
        "violations": violations,
        "worst_slack_m": worst,
        "seconds": time.perf_counter() - t0,
    }


def main(argv: list[str] | None = None) -> int:
    """Print the timing table, or the random-plan safety figures."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument(
        "--random", type=count(0), default=0, metavar="N", help="N random plans"
    )
    ap.add_argument("--seed", type=count(0), default=0)
    ap.add_argument("--repeats", type=count(1), default=15)
    ap.add_argument("--backend", default="osqp", choices=backend_names())
    args = ap.parse_args(argv)
    if args.random:
        r = random_plans(args.random, args.seed)
        print(
            f"random plans: {r['plans']}  returned plans the oracle finds unsafe:"
            f" {r['violations']}  (worst slack {1e3 * r['worst_slack_m']:.3f} mm)"
        )
        print(f"outcomes: {r['outcomes']}")
        print(
            f"time: {r['seconds']:.1f} s ({1e3 * r['seconds'] / r['plans']:.1f} ms per request)"
        )
        return 1 if r["violations"] else 0
    table = rows(args.repeats, args.backend)
    width = max(len(r[0]) for r in table)
    print(f"{'benchmark':<{width}}  {'median ms':>10}  {'p99 ms':>8}")
    for name, med, p99 in table:
        print(f"{name:<{width}}  {med:10.2f}  {p99:8.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
