"""Benchmark: success from step 1 against the training budget, for every learner.

For each sim variant (``--roughness``: 0 is the calibrated, smooth sim; > 0 the
rough variant of docs/sim-world.md), every registered learner of the list is
trained at every budget (training steps per state) on ``--seeds`` seeds by the
experiment runner and evaluated greedily; the table gives the mean success
from step 1 with its standard error over seeds and the smallest budget at
which each learner reaches Ours(100) (Pi-learning, 400 training steps) on the
same seeds. Learners that are not installed are listed with the command that
installs them. Writes ``sample_efficiency.json`` and ``sample_efficiency.png``.

    .venv/bin/python benchmarks/sample_efficiency.py --seeds 20 --jobs 2
    .venv/bin/python benchmarks/sample_efficiency.py --learners pi-learning,gp --budgets 10,40
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

# benchmarks/motion.py and benchmarks/perception.py would shadow the packages.
sys.path[:] = [
    p for p in sys.path if Path(p or ".").resolve() != Path(__file__).parent.resolve()
]

import matplotlib  # noqa: E402

from bagbot.cli.arg_types import count, listed, number  # noqa: E402

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from bagbot import registry  # noqa: E402
from bagbot.config import RunConfig  # noqa: E402
from bagbot.efficiency import (  # noqa: E402
    LEARNERS,
    format_table,
    run_sample_efficiency,
    split_available,
)
from perception.profiles import load_profile  # noqa: E402
from plugins.errors import BagbotError  # noqa: E402


def _plot(results: list[dict], path: Path) -> None:
    fig, axes = plt.subplots(
        1, len(results), figsize=(6 * len(results), 4.5), squeeze=False
    )
    for ax, result in zip(axes[0], results, strict=True):
        names = dict.fromkeys(p["learner"] for p in result["points"])
        for name in names:
            mine = sorted(
                (p for p in result["points"] if p["learner"] == name),
                key=lambda p: p["training_steps"],
            )
            if name == "pi-learning" and len(mine) == 1:
                continue  # only the reference: drawn as the line below
            ax.errorbar(
                [p["training_steps"] for p in mine],
                [p["mean"] for p in mine],
                yerr=[p["se"] for p in mine],
                marker="o",
                capsize=3,
                label=name,
            )
        ref = result["reference"]
        ax.axhline(ref["mean"], color="k", ls="--", lw=1, label="Ours(100)")
        ax.axvline(160, color="grey", ls=":", lw=1, label="40 % of 400")
        ax.set_xlabel("training steps (4 x steps per state)")
        ax.set_ylabel("success from step 1 (mean ± s.e. over seeds)")
        ax.set_title(
            f"{result['settings']['bag']}, roughness {result['settings']['roughness']}"
        )
        ax.set_ylim(-0.02, 1.02)
        ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def main() -> int:
    """Run the benchmark, print the tables, write the JSON and the plot."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=count(1), default=20)
    parser.add_argument(
        "--budgets", type=listed(count(1)), default="10,20,30,40,50,100"
    )
    parser.add_argument("--learners", default=",".join(LEARNERS))
    parser.add_argument("--roughness", type=listed(number(0.0)), default="0,0.3")
    parser.add_argument("--bag", default="bag1")
    parser.add_argument("--planning", choices=("full", "skip"), default="skip")
    parser.add_argument(
        "--observer", choices=("perception", "oracle"), default="oracle"
    )
    parser.add_argument("--attempts", type=count(1), default=10)
    parser.add_argument("--jobs", type=count(1), default=1)
    parser.add_argument("--out", default="results/sample_efficiency")
    args = parser.parse_args()
    budgets = args.budgets
    wanted = [n.strip() for n in args.learners.split(",") if n.strip()]
    learners = registry.load().learners
    unknown = [n for n in wanted if n not in learners.names()]
    if unknown or not wanted:
        parser.error(
            f"--learners: unknown {', '.join(unknown) or '(none given)'}; "
            f"registered: {', '.join(sorted(learners.names()))}"
        )
    present, missing = split_available(wanted, learners)
    for name, hint in missing.items():
        print(f"{name}: not installed; {hint}")
    try:  # every setting refused now (an unknown bag, a bad roughness), not mid-run
        load_profile(args.bag)
        for roughness in args.roughness:
            RunConfig().replace(sim={"bag": args.bag, "roughness": roughness})
    except BagbotError as exc:
        parser.error(str(exc))
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    results = []
    t0 = time.perf_counter()
    for roughness in args.roughness:
        base = RunConfig().replace(
            sim={
                "bag": args.bag,
                "planning": args.planning,
                "observer": args.observer,
                "roughness": roughness,
            },
            eval={"attempts": args.attempts},
        )

        def progress(run: dict, done: int, total: int) -> None:
            wins = run["eval"]["from_step"]["1"]
            print(
                f"  [{done}/{total}] {run['learner']}({run['steps_per_state']}) "
                f"seed {run['seed']}: {wins}/{args.attempts} from step 1",
                file=sys.stderr,
            )

        result = run_sample_efficiency(
            base, present, budgets, range(args.seeds), args.jobs, progress
        )
        results.append(result)
        print(f"\nSuccess from step 1 against budget, roughness {roughness}")
        print(format_table(result, budgets))
    (out / "sample_efficiency.json").write_text(
        json.dumps({"results": results, "missing": missing}, indent=1)
    )
    _plot(results, out / "sample_efficiency.png")
    print(
        f"\nwrote {out / 'sample_efficiency.json'} and {out / 'sample_efficiency.png'}"
    )
    print(f"wall {time.perf_counter() - t0:.0f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
