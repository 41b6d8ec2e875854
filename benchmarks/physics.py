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
        [--config run.toml]   # its [physics] table: compare a model change side by side
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import tempfile
import time
from pathlib import Path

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


def main() -> int:
    """Run the benchmark and print its table."""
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
    args = parser.parse_args()
    try:
        base = RunConfig.load(args.config) if args.config is not None else RunConfig()
    except BagbotError as exc:
        print(f"benchmarks/physics.py: {exc}", file=sys.stderr)
        return 2
    if hasattr(os, "sched_setaffinity"):
        core = args.core if args.core is not None else max(os.sched_getaffinity(0))
        os.sched_setaffinity(0, {core})
    try:  # the run config's world: its bag, table centre and cell config
        world = make_physics_world(base.replace(world="mujoco"), args.seed)
    except BagbotError as exc:
        print(f"benchmarks/physics.py: {exc}", file=sys.stderr)
        return 2
    dt = float(world.sim.model.opt.timestep)
    labels = {
        "asleep": "bag asleep (arm and hand only)",
        "flat": "flat bag awake (2 panels)",
        "folded": "folded bag awake (4 layers)",
        "held": "gripper on cloth (rim welded, 10 cm up)",
    }
    width = 44
    print(f"load average before: {' '.join(f'{v:.1f}' for v in os.getloadavg())}")
    if args.config is not None:
        print(f"[physics] of {args.config}: {base.physics.to_dict()}")
        # what a cell changes (its home, gripper) is not in [physics]
        if base.physics.cell_config:
            print(f"[cell] of {base.physics.cell_config}: {world.cell.to_dict()}")
    print(
        f"{'physics, dt = %g ms' % (dt * 1e3):<{width}} {'steps/CPU s':>11} {'RTF':>6}"
        f" {'contacts':>8} {'iters':>5}"
    )
    for key, label in labels.items():
        steps, ncon, iters = rate(world, key, args.physics_steps)
        print(
            f"{label:<{width}} {steps:11.0f} {steps * dt:6.2f} {ncon:8.0f} {iters:5.1f}"
        )
    world.close()
    if args.skip_training:
        return 0
    segments: dict[tuple[str, bool], list[float]] = {}
    rows = training_steps(base, args.steps_per_state, args.seed, segments)
    print(
        f"{'training step (start state)':<{width}} {'CPU s':>11} {'wall s':>6}"
        f" {'sim s':>8} {'RTF':>5}  status"
    )
    for r in rows:
        # a step that made a set-up kept for the run pays for it once (reuse_setups)
        label = f"s{r['stage']}" + (
            f" (made {r['made']} set-up{'s' if r['made'] > 1 else ''})"
            if r["made"]
            else ""
        )
        print(
            f"{label:<{width}} {r['cpu']:11.1f} {r['wall']:6.1f} {r['sim']:8.1f}"
            f" {r['sim'] / max(r['cpu'], 1e-9):5.2f}  {r['status']}"
        )
    cpus = [r["cpu"] for r in rows]
    print(
        f"{'median (max)':<{width}} {statistics.median(cpus):6.1f} ({max(cpus):.1f})"
        f" {statistics.median([r['wall'] for r in rows]):6.1f}"
        f" {sum(r['sim'] for r in rows) / len(rows):8.1f}"
        f" {sum(r['sim'] for r in rows) / sum(cpus):5.2f}  aim <= 10 s a step"
    )
    total = sum(cpu for _, cpu in segments.values()) or 1e-9
    print(
        f"{'physics CPU by plan segment (all steps)':<{width}} {'CPU s':>11} {'share':>6}"
        f" {'steps':>8} {'steps/CPU s':>11}"
    )
    for (name, awake), (n, cpu) in sorted(segments.items(), key=lambda kv: -kv[1][1]):
        label = f"{name}, bag {'awake' if awake else 'asleep'}"
        print(
            f"{label:<{width}} {cpu:11.1f} {cpu / total:6.0%} {n:8d}"
            f" {n / max(cpu, 1e-9):11.0f}"
        )
    print(f"load average after: {' '.join(f'{v:.1f}' for v in os.getloadavg())}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
