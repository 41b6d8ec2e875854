"""``bagbot execute``: plan one primitive (pair), check it, confirm, and run it on the real arm.

Coordinates are metres in the robot's base frame, ``X,Y,Z`` (write
``--at=X,Y,Z`` when X is negative). PRIMITIVE is a primitive or a pair of Phi
(``grasp+lift``), or ``home``: a joint-space move from where the arm is to the
planner's start pose (checked like any plan).

Order: connect (arm, then gripper, activated) -> read the arm's joints -> plan
from there and pass the plan check -> the safety gate (certification, the box
on the FK TCP, the check re-run on the cell, the start against the measured
joints) -> print what will move -> confirm (unless ``--yes``) -> the gate
again, then the driver. Any driver, built in or from a plugin, is treated the
same way. Ctrl-C cancels the goal and stops the arm.

Exit codes: 0 done; 1 nothing moved (the planner or the safety gate refused,
or the operator said no); 2 bad input or a failure before motion (unreachable host, wrong joint
names or count, gripper not activating, broken cell config); 3 the execution
failed mid-way (the arm was stopped; the message says why); 130 interrupted.
"""

from __future__ import annotations

import argparse
import contextlib
import sys
from typing import Any

import numpy as np

from bagbot.cell_config import load_real_config
from bagbot.cli.checks import (
    check_point_flags,
    flag_int,
    flag_number,
    named_by_flag,
    refuse_height_with_to,
)
from bagbot.cli.dry_run_cmd import parse_point
from bagbot.cli.renamed_flags import add_renamed_flag, take_renamed_flags
from bagbot.cli.run_options import add_link_options
from bagbot.real_driver import create_gated_driver, create_gripper
from bagbot.real_world import console_confirm, describe_plan, playback_speed_scale
from motion.controller import backend_names
from motion.errors import (
    DriverError,
    MotionError,
    PlanCheckError,
    PlanRefusedError,
    UnreachableTarget,
)
from motion.model import RobotModel
from motion.plan import Plan, Segment
from plugins.errors import FlagUsageError
from plugins.states import Primitive, parse_pair

EXIT_NOTHING_MOVED = 1
EXIT_EXECUTION_FAILED = 3


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    """Register ``bagbot execute``."""
    p = subparsers.add_parser(
        "execute",
        help="plan, check, confirm and execute a primitive on the real iiwa",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument(
        "primitive", metavar="PRIMITIVE", help="e.g. grasp+lift, scratch+drag, home"
    )
    p.add_argument("--at", metavar="X,Y,Z", help="primary point, m, base frame")
    p.add_argument(
        "--to", metavar="X,Y,Z", help="complementary point (drag/place/carry), m"
    )
    p.add_argument(
        "--height", type=float, metavar="H", help="LIFT height above the table, m"
    )
    p.add_argument(
        "--driver", default="lbr-ros2", help="arm driver name (default lbr-ros2)"
    )
    p.add_argument(
        "--host",
        help="robot PC running rosbridge_server (with --tunnel: as the robot PC sees it)",
    )
    p.add_argument("--port", type=int, help="rosbridge port (default 9090)")
    p.add_argument(
        "--gripper", default=None, help="gripper name, e.g. robotiq (default: none)"
    )
    p.add_argument(
        "--gripper-port", help="/dev/ttyUSB0, tcp://HOST:PORT or rtu+tcp://HOST:PORT"
    )
    add_link_options(p)
    p.add_argument(
        "--cell-config",
        metavar="TOML",
        help="cell config ([cell] [driver] [gripper] ...)",
    )
    add_renamed_flag(
        p,
        "--playback-speed-scale",
        "--speed-scale",
        type=float,
        metavar="S",
        help="the driver plays the plan at this fraction of its planned speed, (0, 1]",
    )
    p.add_argument("--backend", default="osqp", choices=backend_names())
    p.add_argument("--yes", action="store_true", help="do not ask before moving")
    p.set_defaults(func=run)


def plan_joint_move(
    q_from: Any, q_to: Any, cell: Any, name: str = "joint move"
) -> Plan | None:
    """A checked straight joint-space move from ``q_from`` to ``q_to`` (None: already there).

    TOPP-RA times it under the cell's scaled limits; the plan check then holds it
    to every safety invariant (a straight joint move can still swing through
    the table, and then it is refused with PlanCheckError).
    """
    from motion.check import certify
    from motion.model import RobotModel
    from motion.timing import time_path

    model = RobotModel.load(cell)
    q0, q1 = np.asarray(q_from, dtype=float), np.asarray(q_to, dtype=float)
    if float(np.max(np.abs(q0 - q1))) < 1e-4:
        return None
    traj = time_path(np.linspace(q0, q1, 20), model, cell)
    tcp = np.stack([model.tcp_position(q) for q in traj.q])
    plan = Plan(
        primary=Primitive.CARRY,
        complementary=None,
        segments=(Segment(Primitive.CARRY, name, traj, contact=False, tcp_m=tcp),),
        targets_m={name: tuple(float(v) for v in tcp[-1])},
    )
    return certify(plan, model, cell)  # judged on the model it was timed on


def plan_home(q_from: Any, cell: Any) -> Plan | None:
    """A checked joint-space move from ``q_from`` to the model's home pose (None if there)."""
    from motion.model import RobotModel

    return plan_joint_move(q_from, RobotModel.load(cell).home_q, cell, "home")


def _make_plan(args: argparse.Namespace, q_now: Any, cell: Any) -> Plan | None:
    if args.primitive.strip().lower() == "home":
        return plan_home(q_now, cell)
    first, second = parse_pair(args.primitive)
    from motion.planner import Planner

    planner = Planner(cell=cell, backend=args.backend, start_q=q_now)
    with named_by_flag():
        return planner.plan_primitive(
            first,
            parse_point(args.at, "--at"),
            to_m=parse_point(args.to, "--to"),
            height_m=args.height,
            complementary=second,
        )


def run(args: argparse.Namespace) -> int:
    """Connect, plan, confirm, execute."""
    from bagbot.registry import default_plugins

    take_renamed_flags(args)
    plugins = default_plugins()  # the plugins' primitives become known names
    home = args.primitive.strip().lower() == "home"
    if home:  # a joint move to the start pose: no point, no height
        for flag in ("--at", "--to", "--height"):
            value = getattr(args, flag[2:])
            if value is not None:
                raise FlagUsageError(flag, "cannot be given with home", value)
    else:
        first, second = parse_pair(
            args.primitive
        )  # bad names fail before any connection
        check_point_flags(args, first, second)
        parse_point(args.at, "--at"), parse_point(args.to, "--to")
        refuse_height_with_to(second, args.height, args.to)
    flag_number("--height", args.height, 0.0, 2.0, low_open=True, unit=" m")
    flag_number(
        "--playback-speed-scale", args.playback_speed_scale, 0.0, 1.0, low_open=True
    )
    flag_int("--port", args.port, 1, 65535)
    if args.gripper_port is not None and args.gripper in (None, "", "none"):
        raise FlagUsageError(
            "--gripper-port", "goes with --gripper only", args.gripper_port
        )
    cfg = load_real_config(args.cell_config)
    if not home:  # the request's own faults (a point outside the box, a height
        # above it, a missing --to) are bad input: refused before anything connects
        # (feasibility is judged from the measured joints, below)
        with contextlib.suppress(UnreachableTarget, PlanCheckError):
            _make_plan(args, RobotModel.load(cfg.cell).home_q, cfg.cell)
    driver = create_gated_driver(
        plugins,
        args.driver,
        cfg,
        host=args.host,
        port=args.port,
        playback_speed_scale=args.playback_speed_scale,
        tunnel=args.tunnel,
        ca_file=args.ca_file,
        insecure=args.insecure or None,  # given only when asked for
    )
    raw, gate = driver.driver, driver.gate
    gripper = None
    if args.gripper not in (None, "", "none"):
        gripper = create_gripper(
            plugins,
            args.gripper,
            cfg,
            insecure=bool(args.insecure),
            port=args.gripper_port or None,
        )
    driver.connect()
    try:
        if gripper is not None:
            connect = getattr(gripper, "connect", None)
            if callable(connect):
                connect()
            gripper.activate()
        q_now = driver.joint_state().position
        print(f"arm at {np.round(q_now, 4).tolist()} rad")
        try:
            plan = _make_plan(args, q_now, cfg.cell)
        except (UnreachableTarget, PlanCheckError) as exc:
            print(f"bagbot: nothing moved: {exc}", file=sys.stderr)
            return EXIT_NOTHING_MOVED
        if plan is None:
            print("already at home; nothing to do")
            return 0
        try:  # before the operator is asked: a refused plan is never offered
            gate.admit(plan, gate.measured_q(raw))
        except MotionError as exc:
            print(
                f"bagbot: nothing moved: the safety gate refused the plan: {exc}",
                file=sys.stderr,
            )
            return EXIT_NOTHING_MOVED
        speed = playback_speed_scale(driver)
        print(describe_plan(plan, args.driver, speed))
        if not args.yes and not console_confirm("Move the arm?"):
            print("bagbot: nothing moved (not confirmed)", file=sys.stderr)
            return EXIT_NOTHING_MOVED
        try:
            result = driver.execute(plan, gripper)
        except PlanRefusedError as exc:  # the gate's last look, before the driver
            print(
                f"bagbot: nothing moved: the safety gate refused the plan: {exc}",
                file=sys.stderr,
            )
            return EXIT_NOTHING_MOVED
        except DriverError as exc:
            print(f"bagbot: execution failed, arm stopped: {exc}", file=sys.stderr)
            return EXIT_EXECUTION_FAILED
        print(
            f"done: {len(plan.segments)} segments, max tracking error "
            f"{result.max_tracking_error_rad:.4f} rad; gripper: {result.gripper_log or 'no events'}"
        )
        return 0
    finally:
        if gripper is not None and callable(getattr(gripper, "disconnect", None)):
            gripper.disconnect()
        driver.close()
