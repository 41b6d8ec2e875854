"""Benchmark: the physics world's speed on one core, in one table.

Part 1, physics steps per CPU second (``time.process_time``) in four states,
each measured over ``--physics-steps`` steps with the bag kept awake (island
sleeping off for the measured steps; the asleep row keeps it on):

* bag asleep: the settled flat bag sleeps, the arm and hand step alone;
* flat bag awake: step 2's set-up, the two panels lying on each other;
* folded bag awake: step 1's set-up, four layers;
* gripper on cloth: the folded bag's top rim welded (as a grasp welds it) and
  held 10 cm up, the cloth hanging from the weld.

Part 2, training steps on the MuJoCo world (set-up, render, perceive, select,
plan, gate, physics, render, perceive, update, log): for each start state
s0..s3 the CPU and wall time of the step, its simulated time and the
real-time factor (simulated seconds per CPU second). Aim: <= 10 s per step.
Then where the physics' CPU went: per plan segment (set-up and settling are
"start" and "idle"), with the bag awake or asleep.

The process pins itself to one core (the last one it may use, or
``--core``); the load average is printed beside the wall times, which a
shared machine stretches.

    .venv/bin/python benchmarks/physics.py [--steps-per-state 1] [--seed 0]
        [--config run.toml]   # its [physics] table (and its cell_config's [cell])
        [--against other.toml|defaults]   # at the same time on the other core,
                                          # then the two side by side
"""

from __future__ import annotations

import argparse
import json
import os
import signal
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

sys.path[:] = [
    p for p in sys.path if Path(p or ".").resolve() != Path(__file__).parent.resolve()
]

from bagbot.physics import ensure_gl_backend  # noqa: E402
from bagbot.physics.errors import RenderUnavailableError  # noqa: E402

try:
    ensure_gl_backend()
except RenderUnavailableError as exc:  # before mujoco's import raises on it
    print(f"benchmarks/physics.py: {exc}", file=sys.stderr)
    raise SystemExit(2) from None

import mujoco  # noqa: E402
import numpy as np  # noqa: E402

from bagbot.config import RunConfig  # noqa: E402
from bagbot.physics.factory import make_physics_world  # noqa: E402
from bagbot.physics.world import PhysicsWorld  # noqa: E402
from bagbot.training import Trainer  # noqa: E402
from plugins.errors import BagbotError  # noqa: E402

SLEEP_BIT = int(mujoco.mjtEnableBit.mjENBL_SLEEP)


def hold_rim_up(world: PhysicsWorld, lift_m: float = 0.10) -> None:
    """Weld the top panel's rim to the set-up hand and raise it ``lift_m`` (0.5 s)."""
    sim, mesh = world.sim, world.sim.bag
    assert mesh is not None
    rim = np.array([v for v in mesh.mouth_top if mesh.top[v]], dtype=np.int64)
    start = sim.bag_positions()[rim]
    hand = start.mean(axis=0)
    sim.data.mocap_pos[sim.hand_mocap] = hand
    sim.forward()
    world.driver.gripper.weld.attach(rim, sim.hand_body)
    sim.wake()
    n = sim.steps_for(0.5)
    for k in range(1, n + 1):
        sim.data.mocap_pos[sim.hand_mocap] = hand + np.array([0.0, 0.0, lift_m * k / n])
        sim.step()


def rate(world: PhysicsWorld, state: str, n: int) -> tuple[float, float, float]:
    """Physics steps per CPU second in ``state``; mean contacts and solver iterations."""
    sim = world.sim
    m, d = sim.model, sim.data
    world.reset(start_step={"asleep": 2, "flat": 2, "folded": 1, "held": 1}[state])
    if state == "held":
        hold_rim_up(world)
    if state == "asleep":
        sim.step(sim.steps_for(1.0))  # a settled bag falls asleep
    else:
        sim.wake()
        m.opt.enableflags &= ~SLEEP_BIT
    ncon = iters = 0
    t0 = time.process_time()  # CPU time: the machine may be shared
    for _ in range(n):
        mujoco.mj_step(m, d)
        ncon += d.ncon
        iters += int(d.solver_niter[: max(d.nisland, 1)].max())
    cpu = time.process_time() - t0
    m.opt.enableflags |= SLEEP_BIT
    return n / cpu, ncon / n, iters / n


def watch_segments(
    world: PhysicsWorld, into: dict[tuple[str, bool], list[float]]
) -> None:
    """Count each physics step's CPU time by the driver's segment and the bag's wakefulness.

    ``into`` maps (segment, bag awake) to [steps, CPU seconds]; set-ups and
    settling count as the segment names "start" and "idle".
    """
    sim = world.sim
    m, d = sim.model, sim.data
    tree = int(m.body_treeid[sim.bag_bodies[0]])
    step = sim.step

    def timed(n: int = 1) -> None:
        for _ in range(int(n)):
            t0 = time.process_time()
            step(1)
            cell = into.setdefault(
                (world.driver.segment, bool(d.tree_awake[tree])), [0, 0.0]
            )
            cell[0] += 1
            cell[1] += time.process_time() - t0

    sim.step = timed  # type: ignore[method-assign]


def training_steps(
    base: RunConfig,
    steps_per_state: int,
    seed: int,
    segments: dict[tuple[str, bool], list[float]] | None = None,
) -> list[dict[str, float]]:
    """CPU, wall and simulated seconds of each training step of a short run."""
    config = base.replace(
        world="mujoco",
        train={"steps_per_state": steps_per_state, "seed": seed},
    )
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        trainer = Trainer(config, Path(tmp) / "run")
        trainer.open_run_dir(fresh=True)
        trainer.loop.prepare()
        sim = trainer.world.sim
        if segments is not None:
            watch_segments(trainer.world, segments)
        try:
            while not trainer.finished():
                made0 = len(trainer.world.info()["made_set_ups"])
                n0, t0, c0 = sim.steps, time.perf_counter(), time.process_time()
                record = trainer.step()
                rows.append(
                    {
                        "made": len(trainer.world.info()["made_set_ups"]) - made0,
                        "stage": int(record.get("stage", 0)),
                        "wall": time.perf_counter() - t0,
                        "cpu": time.process_time() - c0,
                        "sim": (sim.steps - n0) * float(sim.model.opt.timestep),
                        "status": record.get("status", "?"),
                        "reward": record.get("reward"),
                    }
                )
        finally:
            trainer.close()
    return rows


LABELS = {
    "asleep": "bag asleep (arm and hand only)",
    "flat": "flat bag awake (2 panels)",
    "folded": "folded bag awake (4 layers)",
    "held": "gripper on cloth (rim welded, 10 cm up)",
}
WIDTH = 44
DEFAULT_PHYSICS = RunConfig().physics.to_dict()


def measure(base: RunConfig, args: argparse.Namespace) -> dict[str, Any]:
    """Both parts on this process's core: the step rates, then the training steps and segments."""
    world = make_physics_world(base.replace(world="mujoco"), args.seed)
    out: dict[str, Any] = {
        "load_before": os.getloadavg(),
        "dt": float(world.sim.model.opt.timestep),
        "physics": base.physics.to_dict(),
        "cell": world.cell.to_dict(),
        "rates": {},
        "rows": [],
        "segments": [],
    }
    for key in LABELS:
        out["rates"][key] = rate(world, key, args.physics_steps)
    world.close()
    if not args.skip_training:
        segments: dict[tuple[str, bool], list[float]] = {}
        out["rows"] = training_steps(base, args.steps_per_state, args.seed, segments)
        out["segments"] = [
            [name, awake, n, cpu] for (name, awake), (n, cpu) in segments.items()
        ]
    out["load_after"] = os.getloadavg()
    return out


def step_label(row: dict[str, Any]) -> str:
    """The row's state, with "(made 1 set-up)" for a step that made a set-up kept for the run."""
    made = int(row["made"])
    return f"s{row['stage']}" + (
        f" (made {made} set-up{'s' if made > 1 else ''})" if made else ""
    )


def print_report(result: dict[str, Any], title: str) -> None:
    """One run's tables: the step rates, the training steps, the physics CPU by segment."""
    dt = result["dt"]
    print(f"== {title}")
    changed = {
        k: v for k, v in result["physics"].items() if DEFAULT_PHYSICS.get(k) != v
    }
    print(f"[physics] unlike the defaults: {changed or 'none'}")
    cell = result["cell"]
    home = cell["home_q_rad"] or "the arm data's"
    print(f"[cell]: gripper {cell['gripper']!r}, home_q_rad {home}")
    print(f"load average before: {' '.join(f'{v:.1f}' for v in result['load_before'])}")
    print(
        f"{'physics, dt = %g ms' % (dt * 1e3):<{WIDTH}} {'steps/CPU s':>11} {'RTF':>6}"
        f" {'contacts':>8} {'iters':>5}"
    )
    for key, label in LABELS.items():
        steps, ncon, iters = result["rates"][key]
        print(
            f"{label:<{WIDTH}} {steps:11.0f} {steps * dt:6.2f} {ncon:8.0f} {iters:5.1f}"
        )
    rows = result["rows"]
    if rows:
        print(
            f"{'training step (start state)':<{WIDTH}} {'CPU s':>11} {'wall s':>6}"
            f" {'sim s':>8} {'RTF':>5}  status"
        )
        for r in rows:
            # a step that made a set-up kept for the run pays for it once (reuse_setups)
            print(
                f"{step_label(r):<{WIDTH}} {r['cpu']:11.1f} {r['wall']:6.1f} {r['sim']:8.1f}"
                f" {r['sim'] / max(r['cpu'], 1e-9):5.2f}  {r['status']}"
            )
        cpus = [r["cpu"] for r in rows]
        print(
            f"{'median (max)':<{WIDTH}} {statistics.median(cpus):6.1f} ({max(cpus):.1f})"
            f" {statistics.median([r['wall'] for r in rows]):6.1f}"
            f" {sum(r['sim'] for r in rows) / len(rows):8.1f}"
            f" {sum(r['sim'] for r in rows) / sum(cpus):5.2f}  aim <= 10 s a step"
        )
        segments = result["segments"]
        total = sum(cpu for *_, cpu in segments) or 1e-9
        print(
            f"{'physics CPU by plan segment (all steps)':<{WIDTH}} {'CPU s':>11} {'share':>6}"
            f" {'steps':>8} {'steps/CPU s':>11}"
        )
        for name, awake, n, cpu in sorted(segments, key=lambda row: -row[3]):
            label = f"{name}, bag {'awake' if awake else 'asleep'}"
            print(
                f"{label:<{WIDTH}} {cpu:11.1f} {cpu / total:6.0%} {n:8d}"
                f" {n / max(cpu, 1e-9):11.0f}"
            )
    print(f"load average after: {' '.join(f'{v:.1f}' for v in result['load_after'])}")


def print_side_by_side(
    this: dict[str, Any], other: dict[str, Any], names: tuple[str, str]
) -> None:
    """The two runs' figures in one table: the step rates and each training step's CPU s."""
    a, b = names
    print(f"== side by side: {a} | {b} (one core each, at the same time)")
    print(f"{'steps per CPU s':<{WIDTH}} {a[-26:]:>26} {b[-26:]:>26}")
    for key, label in LABELS.items():
        print(
            f"{label:<{WIDTH}} {this['rates'][key][0]:26.0f} {other['rates'][key][0]:26.0f}"
        )
    if not (this["rows"] and other["rows"]):
        return
    print(f"{'training step, CPU s':<{WIDTH}} {a[-26:]:>26} {b[-26:]:>26}")
    for k in range(max(len(this["rows"]), len(other["rows"]))):
        cells = []
        for rows in (this["rows"], other["rows"]):
            r = rows[k] if k < len(rows) else None
            cells.append(f"{r['cpu']:.1f} {step_label(r)}" if r else "-")
        print(f"{f'step {k + 1}':<{WIDTH}} {cells[0]:>26} {cells[1]:>26}")
    for name, pick in (("median", statistics.median), ("in all", sum)):
        values = [pick([r["cpu"] for r in res["rows"]]) for res in (this, other)]
        print(f"{name:<{WIDTH}} {values[0]:26.1f} {values[1]:26.1f}")


def other_core(core: int) -> int:
    """A core this process may use other than ``core`` (SystemExit when there is none)."""
    cores = sorted(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else []
    spare = [c for c in cores if c != core]
    if not spare:
        print(
            "benchmarks/physics.py: --against runs the two configs at once, one core "
            f"each; this process may use only {cores}",
            file=sys.stderr,
        )
        raise SystemExit(2)
    return spare[0]


def main() -> int:
    """Run the benchmark and print its table (two runs side by side with --against)."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps-per-state", type=int, default=1)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--physics-steps", type=int, default=300)
    parser.add_argument("--core", type=int, default=None)
    parser.add_argument(
        "--skip-training", action="store_true", help="part 1 only (the step rates)"
    )
    parser.add_argument(
        "--config",
        type=Path,
        default=None,
        help="a run config whose [physics] table builds the world (default: the defaults)",
    )
    parser.add_argument(
        "--against",
        default=None,
        metavar="CONFIG.toml|defaults",
        help="also run this config (or the defaults) at the same time on another core, "
        "and print the two side by side",
    )
    parser.add_argument("--json-out", type=Path, default=None, help=argparse.SUPPRESS)
    args = parser.parse_args()
    for flag, value, low in (
        ("--steps-per-state", args.steps_per_state, 1),
        ("--physics-steps", args.physics_steps, 1),
        ("--seed", args.seed, 0),
    ):
        if value < low:
            parser.error(f"{flag}: {value} is not an integer >= {low}")
    if args.core is not None and hasattr(os, "sched_getaffinity"):
        allowed = sorted(os.sched_getaffinity(0))
        if args.core not in allowed:
            parser.error(
                f"--core: {args.core} is not a core this process may use {allowed}"
            )
    try:
        base = RunConfig.load(args.config) if args.config is not None else RunConfig()
        if args.against not in (None, "defaults"):
            RunConfig.load(Path(args.against))  # refused now, not after a long run
    except BagbotError as exc:
        print(f"benchmarks/physics.py: {exc}", file=sys.stderr)
        return 2
    core = None
    if hasattr(os, "sched_setaffinity"):
        core = args.core if args.core is not None else max(os.sched_getaffinity(0))
    child = None
    if args.against is not None:
        cmd = [sys.executable, __file__, "--core", str(other_core(core or 0))]
        cmd += [
            "--steps-per-state",
            str(args.steps_per_state),
            "--seed",
            str(args.seed),
        ]
        cmd += ["--physics-steps", str(args.physics_steps)]
        cmd += ["--skip-training"] if args.skip_training else []
        if args.against != "defaults":
            cmd += ["--config", args.against]
        results_file = Path(tempfile.mkstemp(suffix=".json")[1])
        # the other half dies with this process (Ctrl-C, a crash, kill -9)
        child = subprocess.Popen(
            [*cmd, "--json-out", str(results_file)], preexec_fn=_die_with_parent
        )
    try:
        return _run(args, base, core, child, results_file if child else None)
    finally:
        if child is not None:
            if child.poll() is None:
                child.kill()
                child.wait()
            results_file.unlink(missing_ok=True)


def _die_with_parent() -> None:
    """In the side-by-side child: SIGKILL when the parent exits (Linux), so no run is orphaned."""
    try:
        import ctypes

        pr_set_pdeathsig = 1
        ctypes.CDLL(None, use_errno=True).prctl(pr_set_pdeathsig, signal.SIGKILL)
    except (OSError, AttributeError):  # not Linux: the parent's finally kills it
        pass


def _run(
    args: argparse.Namespace,
    base: RunConfig,
    core: int | None,
    child: subprocess.Popen | None,
    results_file: Path | None,
) -> int:
    """Measure on this core, print; with a child, wait for its half and print both side by side."""
    if core is not None:
        os.sched_setaffinity(0, {core})
    try:
        result = measure(base, args)
    except BagbotError as exc:
        print(f"benchmarks/physics.py: {exc}", file=sys.stderr)
        return 2
    if args.json_out is not None:  # the side-by-side run's other half
        args.json_out.write_text(json.dumps(result), encoding="utf-8")
        return 0
    this_name = str(args.config) if args.config is not None else "defaults"
    print_report(result, this_name)
    if child is None or results_file is None:
        return 0
    if child.wait() != 0:
        print(
            f"benchmarks/physics.py: the run of {args.against} failed", file=sys.stderr
        )
        return 2
    other = json.loads(results_file.read_text(encoding="utf-8"))
    print_report(other, args.against)
    print_side_by_side(result, other, (this_name, args.against))
    return 0


if __name__ == "__main__":
    try:
        raise SystemExit(main())
    except (
        KeyboardInterrupt
    ):  # Ctrl-C: the side-by-side half is killed in main's finally
        print("benchmarks/physics.py: interrupted", file=sys.stderr)
        raise SystemExit(130) from None
