"""The paper's experiment matrix on the sim world: train, evaluate, aggregate.

``run_paper`` trains every row of the matrix (Ours(10/30/50/100) = Pi-learning
with that many training steps per state, Q-learning with the same budgets,
and the three bandits at the largest budget) over several seeds, evaluates
each trained learner (Table 4's per-step and from-step successes), evaluates
the Ours(largest) learners on Bag 1, 2 and 3 (Table 5), and aggregates the
means over seeds. The deep baselines (DQN, A2C, MaskablePPO) run at the
largest budget like the bandits when their extra is installed; a row whose
learner factory reports itself ``unavailable()`` is not run but listed in
the summary's ``unavailable`` with the reason (the install command).
:mod:`bagbot.report` prints the tables and draws Fig. 6.

The (row, seed) tasks run on an executor of :mod:`bagbot.sweep`: a local
process pool by default, or Ray tasks; results come back in task order, so the
summary is the same wherever they ran (apart from the wall times).
"""

from __future__ import annotations

import logging
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

from bagbot.config import RunConfig
from bagbot.run_errors import RunStoppedError
from bagbot.sweep import Executor, LocalExecutor

log = logging.getLogger(__name__)

# The paper's real-robot figures (Bag 1 unless said), for the tables' "paper" columns.
PAPER_TABLE2 = {  # approach: (total reward, training minutes, total training steps)
    "Ours (100)": (1.9608, 173, 400),
    "Ours (50)": (1.7, 95, 200),
    "Ours (30)": (0.99, 62, 120),
    "Ours (10)": (0.2475, 18, 40),
    "DQN": (1.03, 198, 400),
    "A2C": (0.6488, 186, 400),
}
PAPER_TABLE3 = {  # approach: reward of steps 1..4 after training
    "Ours (100)": (0.5, 0.241, 0.49, 0.73),
    "Ours (50)": (0.46, 0.28, 0.44, 0.52),
    "Ours (30)": (0.39, 0.248, 0.43, 0.22),
    "Ours (10)": (0.366, 0.014, 0.5, 0.11),
    "DQN": (0.51, 0.02, 0.12, 0.38),
    "A2C": (0.47, 0.07, 0.1, 0.009),
}
PAPER_TABLE4 = {  # approach: successes /10 of steps 1..4, from step 1, from step 2
    "Ours (100)": (7, 9, 9, 10, 6, 8),
    "Ours (50)": (7, 7, 9, 10, 5, 6),
    "Ours (30)": (2, 4, 10, 10, 1, 4),
    "Ours (10)": (0, 0, 10, 6, 0, 0),
    "DQN": (4, 1, 10, 9, 0, 2),
    "A2C": (2, 1, 10, 10, 0, 1),
}
PAPER_TABLE5 = {  # bag: successes /10 of steps 1..4, from step 1, from step 2
    "Bag 1": (6, 8, 9, 9, 6, 8),
    "Bag 2": (4, 6, 10, 8, 2, 5),
    "Bag 3": (5, 8, 10, 9, 3, 7),
}
PAPER_MINUTES_400 = 173

LEARNER_LABELS = {
    "pi-learning": "Ours",
    "q-learning": "Q-learning",
    "eps-greedy": "eps-greedy",
    "ucb1": "UCB1",
    "thompson": "Thompson",
    "gp": "GP",
    "dqn": "DQN",
    "a2c": "A2C",
    "maskable-ppo": "MaskablePPO",
}
#: The learners of the paper's matrix, in table order.
PAPER_LEARNERS = (
    "pi-learning",
    "q-learning",
    "eps-greedy",
    "ucb1",
    "thompson",
    "dqn",
    "a2c",
    "maskable-ppo",
)


@dataclass(frozen=True)
class Row:
    """One row of the matrix: a learner at a budget."""

    learner: str
    steps_per_state: int

    @property
    def label(self) -> str:
        """The paper's name: "Ours (100)", "Q-learning (100)", ..."""
        return (
            f"{LEARNER_LABELS.get(self.learner, self.learner)} ({self.steps_per_state})"
        )


def paper_rows(
    budgets: Sequence[int] = (100, 50, 30, 10),
    learners: Sequence[str] = PAPER_LEARNERS,
) -> list[Row]:
    """Pi-learning and Q-learning at every budget, the others at the largest."""
    rows: list[Row] = []
    top = max(budgets)
    for learner in learners:
        if learner in ("pi-learning", "q-learning"):
            rows.extend(Row(learner, b) for b in budgets)
        else:
            rows.append(Row(learner, top))
    return rows


def unavailable_rows(rows: list[Row], plugins: Any = None) -> dict[str, str]:
    """Label -> reason for the rows whose learner cannot run here (a missing extra).

    A learner factory may carry ``unavailable() -> str | None``; the
    deep baselines' does, naming the install command of their extra.
    """
    from bagbot.registry import default_plugins

    registry = (plugins or default_plugins()).learners
    out = {}
    for row in rows:
        check = getattr(registry.get(row.learner), "unavailable", None)
        reason = check() if callable(check) else None
        if reason:
            out[row.label] = reason
    return out


def check_row_caps(base: RunConfig, rows: list[Row], plugins: Any = None) -> None:
    """ConfigError before any row runs if a row's learner caps fewer actions than the grids give."""
    from bagbot.action_cap import check_before_world, learner_cap
    from bagbot.registry import default_plugins

    registry = (plugins or default_plugins()).learners
    for name in dict.fromkeys(r.learner for r in rows):
        check_before_world(
            base, learner_cap(registry.get(name)), f"the learner {name!r}"
        )


def check_world_configs(
    base: RunConfig, bags: Sequence[str], plugins: Any = None
) -> None:
    """The world factory's ``check_config`` (if it has one) for the run's bag and each evaluation bag, before any row."""
    from bagbot.registry import default_plugins

    check = getattr(
        (plugins or default_plugins()).worlds.get(base.world), "check_config", None
    )
    if check is None:
        return
    for bag in dict.fromkeys((base.sim.bag, *bags)):
        check(base.replace(sim={"bag": bag}))


def _train_eval(
    task: tuple[dict[str, Any], str, int, int, tuple[str, ...]],
) -> dict[str, Any]:
    """Worker: train one (row, seed), evaluate it, and on other bags if asked."""
    from bagbot import evaluation, training

    base, learner, steps, seed, bags = task
    config = RunConfig.from_mapping(base).replace(
        train={"learner": learner, "steps_per_state": steps, "seed": seed}
    )
    t0 = time.perf_counter()
    trainer = training.Trainer(config)
    try:
        summary = trainer.run()
    except RunStoppedError as exc:
        # the row is left out of the tables; the matrix's other rows go on
        row = f"experiment row {learner}, {steps} steps per state, seed {seed}"
        named = RunStoppedError("", exc.failures, exc.limit, exc.last_message, row)
        log.warning("%s", named)
        return {
            "learner": learner,
            "steps_per_state": steps,
            "seed": seed,
            "stopped": str(named),
            "bags": {},
            "wall_s": time.perf_counter() - t0,
        }
    result = evaluation.evaluate(config, trainer.learner)
    out: dict[str, Any] = {
        "learner": learner,
        "steps_per_state": steps,
        "seed": seed,
        "train": summary,
        "eval": result.to_dict(),
        "curve": trainer.curve,
        "bags": {},
    }
    for bag in bags:
        bag_config = config.replace(
            sim={"bag": bag}, eval={"seed_offset": config.eval.seed_offset + 7919}
        )
        out["bags"][bag] = evaluation.evaluate(bag_config, trainer.learner).to_dict()
    out["wall_s"] = time.perf_counter() - t0
    return out


def _mean(values: list[float]) -> float:
    return sum(values) / len(values) if values else 0.0


def aggregate(runs: list[dict[str, Any]], rows: list[Row]) -> dict[str, Any]:
    """Means over seeds per row: Table 2-4 figures, curves; Table 5 per bag."""
    table: dict[str, Any] = {}
    for row in rows:
        theirs = [
            r
            for r in runs
            if r["learner"] == row.learner
            and r["steps_per_state"] == row.steps_per_state
        ]
        mine = [r for r in theirs if "stopped" not in r]  # a stopped run has no table
        if not mine:
            continue
        states = ("s0", "s1", "s2", "s3")
        rewards = [
            _mean([r["train"]["per_state"][s]["mean_reward"] for r in mine])
            for s in states
        ]
        per_step = [
            _mean([r["eval"]["per_step"][str(k)] for r in mine]) for k in (1, 2, 3, 4)
        ]
        from_step = [
            _mean([r["eval"]["from_step"][str(k)] for r in mine]) for k in (1, 2)
        ]
        curves = {}
        for s in states:
            seqs = [[c["reward"] for c in r["curve"] if c["state"] == s] for r in mine]
            length = min(len(q) for q in seqs) if seqs else 0
            curves[s] = [_mean([q[i] for q in seqs]) for i in range(length)]
        table[row.label] = {
            "learner": row.learner,
            "steps_per_state": row.steps_per_state,
            "seeds": len(mine),
            "stopped_seeds": len(theirs) - len(mine),
            "total_reward": sum(rewards),
            "reward_per_step": rewards,
            "training_steps": _mean([r["train"]["steps"] for r in mine]),
            "robot_minutes": _mean([r["train"]["robot_time_s"] for r in mine]) / 60.0,
            "success_per_step": per_step,
            "success_from_step": from_step,
            "curves": curves,
        }
    bags: dict[str, Any] = {}
    for run in runs:
        for bag, result in run["bags"].items():
            bags.setdefault(bag, []).append(result)
    table5 = {
        bag: {
            "seeds": len(results),
            "success_per_step": [
                _mean([r["per_step"][str(k)] for r in results]) for k in (1, 2, 3, 4)
            ],
            "success_from_step": [
                _mean([r["from_step"][str(k)] for r in results]) for k in (1, 2)
            ],
        }
        for bag, results in sorted(bags.items())
    }
    return {"rows": table, "bags": table5}


def run_paper(
    base: RunConfig,
    seeds: Sequence[int] = (0, 1, 2),
    rows: list[Row] | None = None,
    bags: Sequence[str] = ("bag1", "bag2", "bag3"),
    jobs: int = 1,
    on_done: Callable[[dict[str, Any], int, int], None] | None = None,
    executor: Executor | None = None,
) -> dict[str, Any]:
    """Run the matrix; returns ``{"rows", "bags", "runs", "stopped", "settings"}``.

    A run that ``train.max_failed_in_a_row`` stopped is in ``"runs"`` with its
    message under ``"stopped"`` (also listed in ``"stopped"``), not in the
    tables; the matrix's other runs go on.

    ``executor`` runs the (row, seed) tasks (default: ``LocalExecutor(jobs)``).
    """
    rows = rows if rows is not None else paper_rows()
    unavailable = unavailable_rows(rows)
    rows = [r for r in rows if r.label not in unavailable]
    check_row_caps(base, rows)
    check_world_configs(base, bags)
    top = (
        max(r.steps_per_state for r in rows if r.learner == "pi-learning")
        if any(r.learner == "pi-learning" for r in rows)
        else None
    )
    base_dict = base.to_dict()
    tasks = []
    for row in rows:
        for seed in seeds:
            extra = (
                tuple(bags)
                if row.learner == "pi-learning" and row.steps_per_state == top
                else ()
            )
            tasks.append(
                (base_dict, row.learner, row.steps_per_state, int(seed), extra)
            )
    t0 = time.perf_counter()
    executor = executor if executor is not None else LocalExecutor(jobs)
    runs = executor.map(_train_eval, tasks, on_done)
    summary = aggregate(runs, rows)
    summary["unavailable"] = unavailable
    summary["stopped"] = [r["stopped"] for r in runs if "stopped" in r]
    summary["settings"] = {
        "world": base.world,
        "seeds": list(seeds),
        "rows": [r.label for r in rows],
        "bags": list(bags),
        "attempts": base.eval.attempts,
        "planning": base.sim.planning,
        "observer": base.sim.observer,
        "perception": base.to_dict()["perception"],
        "executor": executor.name,
        "wall_s": time.perf_counter() - t0,
    }
    summary["runs"] = [{k: v for k, v in r.items() if k != "curve"} for r in runs]
    return summary
