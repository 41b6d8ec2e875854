"""Motion benchmark: controller tick per backend against a raw Placo anchor, TOPP-RA, plans.

Run: ``.venv/bin/python benchmarks/motion.py [--ticks N] [--plans N]``. Prints one table.
The first rows are the anchor: a raw ``placo.KinematicsSolver`` tick (all C++:
its own FK, the same tasks, joint and velocity limits, a half-space constraint
with one row per collision sphere) on the same arm and target stream. Every
backend (osqp, placo, and qpsolvers:<solver> for each solver named) runs on that
stream in the same process, interleaved tick by tick, timed end to end (FK,
Jacobians, QP build, solve, checks) and reported as a ratio to the anchor. The
plan rows (every pair of Phi, and the plan check alone) come from
``benchmarks/motion_plans.py``.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

# this file is called motion.py: keep its folder from shadowing the motion package
_here = str(Path(__file__).resolve().parent)
sys.path[:] = [p for p in sys.path if str(Path(p or ".").resolve()) != _here]

import numpy as np  # noqa: E402
import qpsolvers  # noqa: E402

from bagbot.cli.arg_types import count, listed, one_of  # noqa: E402
from motion.cartesian import servo_line, servo_settings  # noqa: E402
from motion.controller import ControllerSettings, make_controller  # noqa: E402
from motion.model import RobotModel  # noqa: E402
from motion.timing import time_path  # noqa: E402

#: The targets of issue 11, printed beside the rows they judge.
TICK_TARGETS = {
    "osqp": "target median <= 20 us, p99 <= 50 us",
    "placo": "target median <= 12 us",
}
PLAN_TARGET = "target median <= 10 ms, p99 <= 20 ms"
#: Suffix of a backend name benched with its numpy tick (``compiled_tick=False``):
#: the tick before the compiled one, in the same run.
NUMPY = "(numpy)"


def target_stream(n: int, seed: int = 0) -> list[np.ndarray]:
    """A stream of TCP targets: random points held for 40 ticks each, some near the table."""
    rng = np.random.default_rng(seed)
    out: list[np.ndarray] = []
    while len(out) < n:
        p = rng.uniform([0.35, -0.35, 0.0], [0.75, 0.35, 0.45])
        out.extend([p] * 40)
    return out[:n]


class PlacoAnchor:
    """A raw placo KinematicsSolver tick with the controller's tasks, nothing of ours."""

    name = "placo anchor"

    def __init__(self, model: RobotModel) -> None:
        import placo

        from motion.controller.placo_backend import urdf_with_tcp
        from motion.model import TCP_LINK
        from motion.robot_data import urdf_path

        cell = model.cell
        robot = placo.RobotWrapper(
            str(urdf_path()),
            placo.Flags.ignore_collisions,
            urdf_with_tcp(cell.tcp_offset_m),
        )
        lo, hi = model.q_min + cell.guard_band_rad, model.q_max - cell.guard_band_rad
        for k, jname in enumerate(model.joint_names):
            robot.set_joint_limits(jname, float(lo[k]), float(hi[k]))
            robot.set_velocity_limit(
                jname, float(model.v_max[k] * cell.joint_velocity_scale)
            )
        solver = placo.KinematicsSolver(robot)
        solver.mask_fbase(True)
        solver.enable_joint_limits(True)
        solver.enable_velocity_limits(True)
        solver.dt = 0.01
        self.pos = solver.add_position_task(TCP_LINK, np.zeros(3))
        self.pos.configure("tcp_position", "soft", 1.0)
        axis = solver.add_axisalign_task(
            TCP_LINK, np.array([0.0, 0.0, 1.0]), np.array([0.0, 0.0, -1.0])
        )
        axis.configure("tool_down", "soft", 0.1)
        posture = solver.add_joints_task()
        posture.set_joints(dict(zip(model.joint_names, model.home_q, strict=True)))
        posture.configure("posture", "soft", 2e-5)
        solver.add_regularization_task(1e-6)
        n_s = len(model.spheres)
        # one (loose) half-space row per sphere, as the backends carry
        table = solver.add_joint_space_half_spaces_constraint(
            np.zeros((n_s, robot.model.nq)), np.ones(n_s)
        )
        table.configure("table", "hard", 1.0)
        self.robot, self.solver, self.model = robot, solver, model
        self.reset(model.home_q)

    def reset(self, q: np.ndarray) -> None:
        """Put placo's robot at ``q`` (7,) rad."""
        state = self.robot.state.q.copy()
        state[7:] = q
        self.robot.state.q = state
        self.robot.update_kinematics()

    def step(self, target: np.ndarray, contact: bool = False) -> None:
        """One placo tick: set the target, solve and apply, update placo's FK."""
        self.pos.target_world = target
        self.solver.solve(True)
        self.robot.update_kinematics()


def bench_ticks(
    model: RobotModel, names: tuple[str, ...], targets: list[np.ndarray]
) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """Per-tick (wall, CPU) times in s of each backend, interleaved tick by tick.

    Every backend steps on the same target, one after the other, so machine load
    hits them alike; the contact phase is on every other hold. CPU time (the
    thread's own clock) leaves out preemption by other processes.
    """
    ctrls: dict[str, Any] = {PlacoAnchor.name: PlacoAnchor(model)}
    for n in names:
        backend, _, variant = n.partition(" ")
        settings = ControllerSettings(dt_s=0.01, compiled_tick=variant != NUMPY)
        ctrls[n] = make_controller(backend, model, settings=settings)
    names = tuple(ctrls)
    for ctrl in ctrls.values():
        ctrl.reset(model.home_q)
        for t in targets[:200]:  # warm-up
            ctrl.step(t)
        ctrl.reset(model.home_q)
    wall = {n: np.empty(len(targets)) for n in names}
    cpu = {n: np.empty(len(targets)) for n in names}
    clock, cpu_clock = time.perf_counter, time.thread_time
    for k, t in enumerate(targets):
        contact = (k // 40) % 2 == 1
        for n, ctrl in ctrls.items():
            c0 = cpu_clock()
            t0 = clock()
            ctrl.step(t, contact)
            t1 = clock()
            c1 = cpu_clock()
            wall[n][k] = t1 - t0
            cpu[n][k] = c1 - c0
    return {n: (wall[n], cpu[n]) for n in names}


class _TimedAccess:
    """The osqp backend's SolverAccess, with the CPU time of each update and solve kept."""

    def __init__(self, inner: Any) -> None:
        self._inner = inner
        self.ok_status = inner.ok_status
        self.update_s: list[float] = []
        self.solve_s: list[float] = []

    def update(self, *args: Any) -> None:
        c0 = time.thread_time()
        self._inner.update(*args)
        self.update_s.append(time.thread_time() - c0)

    def update_all(self, *args: Any) -> None:
        c0 = time.thread_time()
        self._inner.update_all(*args)
        self.update_s.append(time.thread_time() - c0)

    def solve(self) -> Any:
        c0 = time.thread_time()
        out = self._inner.solve()
        self.solve_s.append(time.thread_time() - c0)
        return out

    def update_rho(self, rho: float) -> None:
        self._inner.update_rho(rho)


def tick_floor(model: RobotModel, targets: list[np.ndarray]) -> dict[str, np.ndarray]:
    """CPU time (s) per tick of the compiled calls inside the (compiled) osqp tick.

    OSQP's data update and its solve (with reading ``info`` and the solution),
    timed through the backend's own access object, and the tick's own kernels
    (``osqp_data``, ``accept``) replayed on the configurations and targets the
    tick saw: the rest of the tick is its Python glue.
    """
    from motion.controller.jit_ticks import accept, osqp_data

    ctrl = make_controller("osqp", model, settings=ControllerSettings(dt_s=0.01))
    out: dict[str, np.ndarray] = {}
    timed = _TimedAccess(ctrl._access)
    ctrl._access = timed
    ctrl.reset(model.home_q)
    seen = []
    for k, t in enumerate(targets):
        seen.append((ctrl.q.copy(), t, (k // 40) % 2 == 1))
        ctrl.step(t, seen[-1][2])
    out["OSQP update"] = np.array(timed.update_s)
    out["OSQP solve"] = np.array(timed.solve_s)
    jt = ctrl._jit
    if jt is not None:
        kern = np.empty(len(seen))
        x = np.zeros(model.n_joints)
        for k, (q, t, contact) in enumerate(seen):
            c0 = time.thread_time()
            osqp_data(jt.ws, q, t, jt.r_yaw, jt.mode3, contact)
            accept(jt.ws, x)
            kern[k] = time.thread_time() - c0
        out["our kernels"] = kern
    return out


def bench_segments(model: RobotModel, n: int) -> tuple[np.ndarray, np.ndarray, int]:
    """(servo times, TOPP-RA times, mean waypoints) for n straight segments between random points."""
    ctrl = make_controller("osqp", model, settings=servo_settings())
    rng = np.random.default_rng(1)
    q = servo_line(ctrl, model.home_q, np.array([0.5, 0.0, 0.3])).q_end
    servo_t, topp_t, sizes = [], [], []
    while len(topp_t) < n:
        goal = rng.uniform([0.35, -0.35, 0.06], [0.75, 0.35, 0.45])
        t0 = time.perf_counter()
        try:
            path = servo_line(ctrl, q, goal)
        except Exception:
            continue
        t1 = time.perf_counter()
        time_path(path.q_rad, model)
        t2 = time.perf_counter()
        servo_t.append(t1 - t0)
        topp_t.append(t2 - t1)
        sizes.append(path.q_rad.shape[0])
        q = path.q_end
    return np.array(servo_t), np.array(topp_t), int(np.mean(sizes))


def plan_rows(repeats: int) -> list[tuple[str, str, str, str]]:
    """Full primitive-pair plans per pair for both backends (benchmarks/motion_plans.py)."""
    import importlib.util

    spec = importlib.util.spec_from_file_location(
        "motion_plans_bench", Path(__file__).with_name("motion_plans.py")
    )
    assert spec is not None and spec.loader is not None
    plans = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(plans)
    out = []
    for backend in ("osqp", "placo"):
        for name, med_ms, p99_ms in plans.rows(repeats, backend):
            note = PLAN_TARGET if name.startswith("plan, any") else ""
            out.append((name, f"{med_ms:9.2f} ms", f"{p99_ms:9.2f} ms", note))
    return out


def us(x: float) -> str:
    """Format seconds as microseconds."""
    return f"{x * 1e6:9.1f} us"


def ms(x: float) -> str:
    """Format seconds as milliseconds."""
    return f"{x * 1e3:9.2f} ms"


def stat_row(
    name: str, samples_s: Any, fmt: Callable[[float], str], note: str
) -> tuple[str, str, str, str]:
    """A table row: name, median and p99 of ``samples_s`` (seconds) formatted, note."""
    return name, fmt(np.median(samples_s)), fmt(np.percentile(samples_s, 99)), note


def main() -> None:
    """Run every row and print the table."""
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--ticks", type=count(1), default=5000)
    ap.add_argument("--segments", type=count(1), default=40)
    ap.add_argument("--plans", type=count(1), default=10, help="repeats per pair")
    ap.add_argument(
        "--solvers",
        type=listed(one_of(qpsolvers.available_solvers, "qpsolvers solver here")),
        default="daqp",
        help="comma-separated qpsolvers solvers to bench as qpsolvers:<name>",
    )
    ap.add_argument(
        "--no-numpy",
        action="store_true",
        help="leave out the numpy ticks (the ticks before the compiled ones)",
    )
    args = ap.parse_args()
    model = RobotModel.load()
    targets = target_stream(args.ticks)
    names: tuple[str, ...] = ("osqp", "placo")
    if not args.no_numpy:
        names += (f"osqp {NUMPY}", f"placo {NUMPY}")
    wanted = list(dict.fromkeys(args.solvers))  # checked by the flag's type
    names += tuple(f"qpsolvers:{s}" for s in wanted)
    ticks = bench_ticks(model, names, targets)
    anchor_wall, anchor_cpu = ticks.pop(PlacoAnchor.name)
    rows = [
        stat_row("tick placo anchor (raw C++)", anchor_wall, us, "wall; the anchor"),
        stat_row("tick placo anchor, CPU time", anchor_cpu, us, "no preemption"),
    ]
    for n, (wall, cpu) in ticks.items():
        ratio = np.median(cpu) / np.median(anchor_cpu)
        note = TICK_TARGETS.get(
            n, "wall; before (the numpy tick)" if NUMPY in n else "wall"
        )
        rows.append(stat_row(f"tick {n}", wall, us, note))
        rows.append(
            stat_row(f"tick {n}, CPU time", cpu, us, f"{ratio:.2f} x anchor (CPU)")
        )
    for part, secs in tick_floor(model, targets).items():
        rows.append(stat_row(f"  inside tick osqp: {part}", secs, us, "CPU; compiled"))
    servo_t, topp_t, m = bench_segments(model, args.segments)
    rows += [
        stat_row("servo one segment (osqp)", servo_t, ms, f"~{m} waypoints"),
        stat_row("TOPP-RA one segment", topp_t, ms, f"{len(topp_t)} segments"),
    ]
    rows += plan_rows(args.plans)
    print(f"{'row':36s} {'median':>12s} {'p99':>12s}  note")
    print("-" * 84)
    for name, med, p99, note in rows:
        print(f"{name:36s} {med:>12s} {p99:>12s}  {note}")
    load = os.getloadavg()
    print(
        f"({len(targets)} ticks per backend; {args.segments} segments; {args.plans} plans;"
        f" load average {load[0]:.2f} on {os.cpu_count()} cores)"
    )


if __name__ == "__main__":
    main()
