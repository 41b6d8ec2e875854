"""``bagbot view RUN_DIR``: replay a run's training steps in a 3D web view.

For each training step in the run directory's ``steps.jsonl`` the page shows
the perceived scene (bag outline, opening, object, the P_s and D_s points),
the action chosen, the plan (TCP path, segments, contact, gripper events, the
arm under a time slider playing at true speed) and the outcome. Serves on
127.0.0.1 and prints the URL; Ctrl+C or the page's Stop button ends it. The
cell (table, workspace box, gripper) is the run's own: the cell config its
``config.toml`` names for a real run (``[real] cell_config``) or a MuJoCo
run (``[physics] cell_config``), the default cell otherwise. Needs
the ``[view]`` extra. Steps logged before the view existed show their text
only (their records carry no ``view`` entry).
"""

from __future__ import annotations

import argparse
from collections.abc import Callable
from typing import Any

from bagbot.cli.interrupts import view_exit_code
from bagbot.view.serve import check_view, serve_until_stopped
from bagbot.view.viewer import first_index, read_steps, run_view


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    """Register ``bagbot view``."""
    parser = subparsers.add_parser(
        "view",
        help="replay a run's training steps in a 3D web view (needs [view])",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("run_dir", metavar="RUN_DIR", help="a run directory")
    parser.add_argument(
        "--step",
        type=int,
        metavar="N",
        help="the log record to show first (default: the first training step)",
    )
    parser.add_argument(
        "--port", type=int, default=8080, help="the page's port (default 8080)"
    )
    parser.set_defaults(func=run)


def prepare(args: argparse.Namespace) -> Callable[[Any], Callable[[], None]]:
    """Check the run, its cell and the port; return the page's builder (``build(server)``)."""
    from bagbot.cell_config import run_cell
    from bagbot.run_dir import load_run_config
    from motion.model import RobotModel

    records = read_steps(args.run_dir)  # a bad run directory is refused before serving
    first_index(records, args.step)  # a --step not in the log, before serving
    # the run's own cell (table, workspace box, gripper mount), as it planned on
    cell = run_cell(load_run_config(args.run_dir), args.run_dir)
    check_view(args.port)
    model = RobotModel.load(cell)
    return lambda server: run_view(server, args.run_dir, args.step, model, cell)


def run(args: argparse.Namespace) -> int:
    """Check everything, then serve until stopped."""
    stopped_by = serve_until_stopped(
        prepare(args), args.port, lambda line: print(line, flush=True)
    )
    return view_exit_code(stopped_by)
