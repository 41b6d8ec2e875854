"""Sample efficiency: success from step 1 against the training budget, per learner.

Each (learner, budget) row is trained and evaluated over several seeds by the
experiment runner (:func:`bagbot.experiments.run_paper`, no Table 5 bags);
this module turns the runs into the mean success from step 1 with its
standard error over seeds, and finds the smallest budget at which a learner
reaches the reference, Ours(100): Pi-learning with 100 training steps per
state (400 in all), run on the same seeds. ``benchmarks/sample_efficiency.py``
prints the table and draws the plot.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from typing import Any

from bagbot.config import RunConfig
from bagbot.experiments import Row, run_paper

#: Every learner the benchmark compares, in the table's order.
LEARNERS: tuple[str, ...] = (
    "pi-learning",
    "q-learning",
    "eps-greedy",
    "ucb1",
    "thompson",
    "gp",
    "dqn",
    "a2c",
    "maskable-ppo",
)
#: The command that installs the learners of an extra that may be missing.
INSTALL_HINTS: dict[str, str] = {
    name: "pip install -e '.[baselines]'" for name in ("dqn", "a2c", "maskable-ppo")
}
#: The reference row: Ours(100).
REFERENCE = Row("pi-learning", 100)


def split_available(
    wanted: Sequence[str], learners: Any
) -> tuple[list[str], dict[str, str]]:
    """The wanted learners that can be built, and the others with how to get them.

    ``learners`` is a learner registry (``names()``, ``get(name)``). A
    registered factory with an ``unavailable()`` that returns a reason (the
    deep baselines without their extra) counts as missing, with that reason.
    """
    registered = set(learners.names())
    present: list[str] = []
    missing: dict[str, str] = {}
    for name in wanted:
        if name not in registered:
            missing[name] = INSTALL_HINTS.get(
                name, "not registered (install its plugin package)"
            )
            continue
        check = getattr(learners.get(name), "unavailable", None)
        reason = check() if callable(check) else None
        if reason:
            missing[name] = str(reason)
        else:
            present.append(name)
    return present, missing


def mean_and_se(values: Sequence[float]) -> tuple[float, float]:
    """Mean and standard error (sample sd / sqrt(n); 0 for one value)."""
    n = len(values)
    if n == 0:
        return math.nan, math.nan
    mean = sum(values) / n
    if n == 1:
        return mean, 0.0
    var = sum((v - mean) ** 2 for v in values) / (n - 1)
    return mean, math.sqrt(var / n)


def run_sample_efficiency(
    base: RunConfig,
    learners: Sequence[str],
    budgets: Sequence[int],
    seeds: Sequence[int],
    jobs: int = 1,
    on_done: Callable[[dict[str, Any], int, int], None] | None = None,
) -> dict[str, Any]:
    """Train and evaluate every (learner, budget) and Ours(100) on ``seeds``.

    Returns ``{"points", "reference", "needed", "settings"}``: ``points`` one
    entry per row with the per-seed successes from step 1 (fractions of the
    ``eval.attempts`` attempts), their mean and standard error; ``reference``
    the Ours(100) entry; ``needed`` per learner the smallest budget (steps per
    state) whose mean reaches the reference's mean, or None.
    """
    rows = [Row(name, int(b)) for name in learners for b in sorted(set(budgets))]
    if REFERENCE not in rows:
        rows.append(REFERENCE)
    summary = run_paper(
        base, seeds=seeds, rows=rows, bags=(), jobs=jobs, on_done=on_done
    )
    attempts = base.eval.attempts
    points = []
    for row in rows:
        wins = [
            r["eval"]["from_step"]["1"] / attempts
            for r in summary["runs"]
            if "stopped" not in r  # a stopped run has no evaluation
            and r["learner"] == row.learner
            and r["steps_per_state"] == row.steps_per_state
        ]
        mean, se = mean_and_se(wins)
        points.append(
            {
                "learner": row.learner,
                "label": row.label,
                "steps_per_state": row.steps_per_state,
                "training_steps": 4 * row.steps_per_state,
                "success_from_step1": wins,
                "mean": mean,
                "se": se,
            }
        )
    reference = next(
        p
        for p in points
        if p["learner"] == REFERENCE.learner
        and p["steps_per_state"] == REFERENCE.steps_per_state
    )
    needed: dict[str, int | None] = {}
    for name in learners:
        mine = sorted(
            (p for p in points if p["learner"] == name),
            key=lambda p: p["steps_per_state"],
        )
        hit = next((p for p in mine if p["mean"] >= reference["mean"]), None)
        needed[name] = hit["steps_per_state"] if hit else None
    return {
        "points": points,
        "reference": reference,
        "needed": needed,
        "settings": {
            **summary["settings"],
            "roughness": base.sim.roughness,
            "bag": base.sim.bag,
        },
    }


def format_table(result: dict[str, Any], budgets: Sequence[int]) -> str:
    """The success-from-step-1 table: one row per learner, one column per budget."""
    budgets = sorted(set(budgets) | {REFERENCE.steps_per_state})
    ref = result["reference"]
    head = (
        ["learner"]
        + [f"{b}/state ({4 * b})" for b in budgets]
        + ["reaches Ours(100) at"]
    )
    lines = [head]
    names = list(dict.fromkeys(p["learner"] for p in result["points"]))
    for name in names:
        cells = [name]
        for b in budgets:
            p = next(
                (
                    q
                    for q in result["points"]
                    if q["learner"] == name and q["steps_per_state"] == b
                ),
                None,
            )
            cells.append("-" if p is None else f"{p['mean']:.2f} ± {p['se']:.2f}")
        need = result["needed"].get(name)
        # the largest budget this learner ran at (the table's columns may add 100)
        top = max(
            (q["steps_per_state"] for q in result["points"] if q["learner"] == name),
            default=0,
        )
        cells.append(
            "-"
            if name not in result["needed"]
            else (
                f"{need}/state = {4 * need} steps ({need}% of 400)"
                if need is not None
                else f"not reached within {top}/state = {4 * top} steps"
            )
        )
        lines.append(cells)
    widths = [max(len(row[k]) for row in lines) for k in range(len(head))]
    out = [
        "  ".join(cell.ljust(w) for cell, w in zip(row, widths, strict=True))
        for row in lines
    ]
    out.insert(1, "  ".join("-" * w for w in widths))
    s = result["settings"]
    out.append(
        f"Ours(100) = {ref['mean']:.2f} ± {ref['se']:.2f} from step 1 "
        f"({len(ref['success_from_step1'])} seeds x {s['attempts']} attempts; "
        f"bag {s['bag']}, roughness {s['roughness']}, planning {s['planning']}, "
        f"observer {s['observer']})"
    )
    return "\n".join(out)
