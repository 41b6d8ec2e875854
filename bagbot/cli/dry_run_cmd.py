"""``bagbot dry-run``: plan one primitive or a pair, check it, run it on the model, report.

Coordinates are metres in the robot's base frame, written ``X,Y,Z`` (use
``--at=X,Y,Z`` when X is negative, so the value is not taken for an option).
``--height`` is the LIFT height above the table plane, metres. A lone ``lift``
goes up where the TCP stands, so it takes ``--height`` and no ``--at``/``--to``.
``--cell`` is a file of cell keys or a cell config of tables (its ``[cell]``
and ``[gate]`` are used).

The plan reaches the dry-run driver only through the safety gate
(``motion.gate``), on the planner's robot model, cell and speed scale, as a
real driver would.

Exit codes: 0 feasible; 1 a well-formed request the planner cannot do safely
(unreachable target, a failed plan check or a refusal by the safety gate: the
report says why, nothing moved); 2 bad input (malformed or out-of-range values, unknown names, a broken
cell file).
"""

from __future__ import annotations

import argparse
import contextlib
import json
import math
import sys
from typing import Any

import numpy as np

from bagbot.cell_config import load_real_config
from bagbot.cli.checks import (
    check_output_file,
    check_point_flags,
    flag_number,
    named_by_flag,
    plot_suffixes,
    refuse_height_with_to,
)
from bagbot.cli.interrupts import view_exit_code
from bagbot.cli.renamed_flags import add_renamed_flag, take_renamed_flags
from motion.cell import MIN_SCALE
from motion.check import PlanChecker, plan_arrays
from motion.controller import backend_names
from motion.drivers.dry_run import DryRunDriver
from motion.errors import PlanCheckError, PlanRefusedError, UnreachableTarget
from motion.gate import SafetyGate
from motion.grippers import gripper_geometry
from motion.plan import Plan
from motion.planner import Planner
from motion.primitive_settings import load_primitive_settings
from motion.timing import TimingError
from plugins.errors import FlagUsageError, InvalidValueError
from plugins.states import parse_pair

#: The 3D view's port when --port is not given.
DEFAULT_VIEW_PORT = 8080
EXIT_INFEASIBLE = 1
#: No point of the cell lies farther than this from the base (the arm reaches 0.82 m).
MAX_COORDINATE_M = 10.0


def parse_point(
    text: str | None, name: str = "point"
) -> tuple[float, float, float] | None:
    """Parse ``X,Y,Z`` (metres; None passes through) or raise naming ``name`` and the text."""
    if text is None:
        return None
    parts = [p.strip() for p in str(text).split(",")]
    try:
        values = tuple(float(p) for p in parts)
    except ValueError:
        raise InvalidValueError(
            name, text, "X,Y,Z in metres, e.g. 0.55,0.0,0.02"
        ) from None
    if len(values) != 3 or not all(
        math.isfinite(v) and abs(v) <= MAX_COORDINATE_M for v in values
    ):
        raise InvalidValueError(
            name,
            text,
            f"three finite comma-separated numbers X,Y,Z within +-{MAX_COORDINATE_M:g} m",
        )
    return values  # type: ignore[return-value]


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    """Register ``bagbot dry-run``."""
    p = subparsers.add_parser(
        "dry-run",
        help="plan a primitive (pair), check it and execute it on the model",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument(
        "primitive", metavar="PRIMITIVE", help="e.g. grasp, grasp+lift, scratch+drag"
    )
    p.add_argument(
        "--at",
        metavar="X,Y,Z",
        help="primary point, m, base frame (every primitive but a lone lift)",
    )
    p.add_argument(
        "--to", metavar="X,Y,Z", help="complementary point (drag/place/carry), m"
    )
    p.add_argument(
        "--height", type=float, metavar="H", help="LIFT height above the table, m"
    )
    p.add_argument("--backend", default="osqp", choices=backend_names())
    p.add_argument(
        "--cell", metavar="TOML", help="cell config (default: built-in cell)"
    )
    p.add_argument("--settings", metavar="TOML", help="[primitives] settings file")
    add_renamed_flag(
        p,
        "--joint-velocity-scale",
        "--speed-scale",
        type=float,
        metavar="S",
        help="fraction of the joint velocity limits the plan is timed to, in [0.01, 1]",
    )
    p.add_argument("--json", action="store_true", help="print the report as JSON")
    p.add_argument(
        "--export", metavar="NPZ", help="write t, q, qd, qdd, tcp (and contact)"
    )
    p.add_argument("--plot", metavar="PNG", help="write joint and clearance plots")
    p.add_argument(
        "--view",
        action="store_true",
        help="serve a 3D view of the plan on 127.0.0.1 (needs the [view] extra); "
        "Ctrl+C stops it",
    )
    p.add_argument(
        "--port", type=int, default=None, help="--view: the page's port (default 8080)"
    )
    p.set_defaults(func=run)


def _r(x: float, nd: int = 6) -> float | None:
    return round(float(x), nd) if math.isfinite(float(x)) else None


def gripper_report(cell: Any) -> dict[str, Any]:
    """The gripper model the plan's collision spheres come from (``[cell] gripper``)."""
    geometry = gripper_geometry(cell.gripper)
    return {
        "model": cell.gripper,
        "title": geometry.title,
        "tcp_offset_m": cell.tcp_offset_m,
        "mount_m": cell.gripper_mount_m,
        "spheres": [s.name for s in geometry.spheres],
    }


def build_report(
    plan: Plan, planner: Planner, checker: PlanChecker, arrays: dict[str, Any]
) -> dict[str, Any]:
    """The JSON-ready report of a feasible plan (see docs/primitives-and-safety.md)."""
    cell = planner.cell
    centres, _ = checker.robot.points(arrays["q"])
    bottom = centres[:, :, 2] - checker.robot.sphere_radii[None, :] - cell.table_z_m
    margin = np.where(
        arrays["contact"][:, None] & checker.robot.sphere_is_finger[None, :],
        cell.contact_margin_m,
        cell.table_margin_m,
    )
    bodies = {}
    for s, name in enumerate(checker.robot.sphere_names):
        k = int(np.argmin(bottom[:, s] - margin[:, s]))
        bodies[name] = {
            "min_clearance_m": _r(bottom[:, s].min()),
            "min_slack_m": _r(bottom[k, s] - margin[k, s]),
            "margin_at_min_m": _r(margin[k, s]),
        }
    v_lim = checker.robot.v_max * planner.joint_velocity_scale
    a_lim = checker.robot.a_max * cell.accel_scale
    joints = {
        name: {
            "peak_qd_over_limit": _r(np.abs(arrays["qd"][:, j]).max() / v_lim[j], 4),
            "peak_qdd_over_limit": _r(np.abs(arrays["qdd"][:, j]).max() / a_lim[j], 4),
        }
        for j, name in enumerate(checker.robot.joint_names)
    }
    segments = []
    final_error = None
    for k, seg in enumerate(plan.segments):
        end = checker.robot.points(seg.trajectory.q[-1:])[1][0]
        key = "return" if seg.name == "return" else f"{seg.primitive.value}.{seg.name}"
        target = plan.targets_m.get(key)
        err = (
            float(np.linalg.norm(end - np.asarray(target)))
            if target is not None
            else None
        )
        if seg.name not in ("return", "leave") and err is not None:
            final_error = err
        segments.append(
            {
                "index": k,
                "primitive": seg.primitive.value,
                "name": seg.name,
                "contact": seg.contact,
                "duration_s": _r(seg.trajectory.duration, 4),
                "end_tcp_m": [_r(v) for v in end],
                "target_m": [_r(v) for v in target] if target is not None else None,
                "end_error_m": _r(err) if err is not None else None,
            }
        )
    return {
        "feasible": True,
        "checked": plan.checked,
        "primitive": plan.primary.value,
        "complementary": plan.complementary.value if plan.complementary else None,
        "backend": planner.backend,
        "duration_s": _r(plan.duration_s, 4),
        "final_tcp_error_m": _r(final_error) if final_error is not None else None,
        "segments": segments,
        "gripper_events": [
            {
                "after_segment": e.after_segment,
                "command": e.command.value,
                "position": e.position,
            }
            for e in plan.gripper_events
        ],
        "min_clearance": bodies,
        "joints": joints,
        "gripper": gripper_report(cell),
        "cell": {
            "table_z_m": cell.table_z_m,
            "table_margin_m": cell.table_margin_m,
            "contact_margin_m": cell.contact_margin_m,
            "tcp_offset_m": cell.tcp_offset_m,
            "gripper": cell.gripper,
            "joint_velocity_scale": planner.joint_velocity_scale,
            "accel_scale": cell.accel_scale,
            "guard_band_rad": cell.guard_band_rad,
            "workspace_min_m": list(cell.workspace_min_m),
            "workspace_max_m": list(cell.workspace_max_m),
            "driver_rate_hz": cell.driver_rate_hz,
        },
    }


def _print_text(report: dict[str, Any]) -> None:
    if not report["feasible"]:
        print(f"feasible: no ({report['reason']})")
        for v in report.get("violations", [])[:10]:
            print(f"  {v}")
        return
    c = report["cell"]
    pair = report["primitive"] + (
        f"+{report['complementary']}" if report["complementary"] else ""
    )
    print(
        f"feasible: yes   {pair}   backend {report['backend']}   checked {report['checked']}"
    )
    print(
        f"duration {report['duration_s']:.3f} s   final TCP error "
        f"{(report['final_tcp_error_m'] or 0) * 1000:.2f} mm"
    )
    print(
        f"cell: table z {c['table_z_m']} m, margins {c['table_margin_m']} / contact "
        f"{c['contact_margin_m']} m, TCP offset {c['tcp_offset_m']} m, joint velocity scale {c['joint_velocity_scale']}"
    )
    print(f"gripper: {report['gripper']['title']} ({report['gripper']['model']})")
    print("segments:")
    for s in report["segments"]:
        mark = " contact" if s["contact"] else ""
        err = (
            ""
            if s["end_error_m"] is None
            else f"  err {s['end_error_m'] * 1000:.2f} mm"
        )
        print(
            f"  {s['index']:2d} {s['primitive']:>7}.{s['name']:<9} {s['duration_s']:7.3f} s{err}{mark}"
        )
    print(
        "minimum clearance per body (sphere bottom above the table; slack over its margin):"
    )
    for name, b in report["min_clearance"].items():
        print(
            f"  {name:<16} {b['min_clearance_m'] * 1000:8.1f} mm   slack {b['min_slack_m'] * 1000:7.1f} mm"
        )
    print("peak |qd|/limit and |qdd|/limit per joint (limits scaled):")
    for name, j in report["joints"].items():
        print(
            f"  {name}  {j['peak_qd_over_limit']:.3f}  {j['peak_qdd_over_limit']:.3f}"
        )


def _save_export(file: Any, arrays: dict[str, Any], planner: Any, checker: Any) -> None:
    """The plan's arrays (t, q, qd, qdd, tcp, contact, segment) and its scale, as .npz."""
    np.savez(
        file,
        t=arrays["t"],
        q=arrays["q"],
        qd=arrays["qd"],
        qdd=arrays["qdd"],
        tcp=arrays["tcp"],
        contact=arrays["contact"],
        segment=arrays["segment"],
        joint_velocity_scale=np.float64(planner.joint_velocity_scale),
        joint_names=np.array(checker.robot.joint_names),
    )


def run(args: argparse.Namespace) -> int:
    """Plan, check, dry-run execute and report; see the module docstring for exit codes."""
    from bagbot.registry import default_plugins

    take_renamed_flags(args)
    default_plugins()  # the plugins' primitives become names parse_pair knows
    first, second = parse_pair(args.primitive)
    check_point_flags(args, first, second)
    at = parse_point(args.at, "--at")
    to = parse_point(args.to, "--to")
    refuse_height_with_to(second, args.height, to)
    flag_number("--height", args.height, 0.0, 2.0, low_open=True, unit=" m")
    flag_number("--joint-velocity-scale", args.joint_velocity_scale, MIN_SCALE, 1.0)
    check_output_file("--export", args.export, (".npz",))
    if args.port is not None and not args.view:  # a port for nothing: say so
        raise FlagUsageError(
            "--port", "goes with --view only (the view's port)", args.port
        )
    if args.view:
        from bagbot.view.serve import check_view

        args.port = DEFAULT_VIEW_PORT if args.port is None else args.port
        check_view(args.port)
    if args.plot is not None:
        check_output_file("--plot", args.plot, plot_suffixes())
    # a file of cell keys, or a cell-config file: its [cell] and [gate] count here
    config = load_real_config(args.cell, flat_ok=True)
    cell = config.cell
    settings = load_primitive_settings(args.settings)
    planner = Planner(
        cell=cell,
        backend=args.backend,
        settings=settings,
        joint_velocity_scale=args.joint_velocity_scale,
    )
    gate = SafetyGate(
        planner.model,
        cell,
        config.gate,
        joint_velocity_scale=planner.joint_velocity_scale,
    )
    driver = DryRunDriver(
        model=planner.model, cell=cell, start_q=planner.start_q, gate=gate
    )
    driver.connect()
    try:
        with named_by_flag():
            plan = planner.plan_primitive(
                first, at, to_m=to, height_m=args.height, complementary=second
            )
        result = driver.execute(plan)  # through the gate
    except (UnreachableTarget, PlanRefusedError, TimingError) as exc:
        report: dict[str, Any] = {"feasible": False, "reason": str(exc)}
        report["gripper"] = gripper_report(cell)
        if isinstance(exc, PlanCheckError):
            report["violations"] = [repr(v) for v in exc.violations]
        if args.json:
            print(json.dumps(report, indent=2))
        else:
            _print_text(report)
        return EXIT_INFEASIBLE
    finally:
        driver.close()
    checker = planner.checker
    arrays = plan_arrays(plan, checker)
    report = build_report(plan, planner, checker, arrays)
    report["executed"] = {
        "success": result.success,
        "gate": {
            "admitted": gate.admitted,
            "refused": gate.refused,
            "start_tolerance_rad": gate.settings.start_tolerance_rad,
        },
        "samples": int(result.t.size),
        "gripper_log": result.gripper_log,
        "tcp_events_m": [
            [p, n, [_r(v) for v in xyz]] for p, n, xyz in result.tcp_events_m
        ],
    }
    if args.export:
        # through a file object: np.savez appends ".npz" to a name ending in ".NPZ"
        with open(args.export, "wb") as exported:
            _save_export(exported, arrays, planner, checker)
        report["export"] = args.export
    if args.plot:
        from bagbot.dry_run_plot import plot_dry_run, plot_title

        plot_dry_run(
            args.plot,
            arrays,
            checker,
            report,
            plot_title(report, at, to, args.height),
        )
        report["plot"] = args.plot
    if args.json:
        print(json.dumps(report, indent=2))
    else:
        _print_text(report)
    if args.view:
        from bagbot.dry_run_plot import plot_title
        from bagbot.view.serve import serve_until_stopped
        from bagbot.view.viewer import plan_view

        title = plot_title(report, at, to, args.height)
        # with --json the page's URL goes to stderr, so stdout stays one document
        out = sys.stderr if args.json else sys.stdout
        # viser prints its banner on stdout: with --json it goes to stderr too
        with contextlib.redirect_stdout(out):
            stopped_by = serve_until_stopped(
                lambda server: plan_view(server, planner, plan, title),
                args.port,
                lambda line: print(line, file=out, flush=True),
            )
        return view_exit_code(stopped_by)
    return 0
