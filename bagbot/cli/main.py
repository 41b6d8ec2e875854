"""Entry point of the ``bagbot`` command.

Every command lives in its own module exposing ``add_parser(subparsers)``; the
module sets ``func`` on its parser. A :class:`~plugins.errors.BagbotError`
becomes one line on stderr and exit code 2, never a traceback.
"""

from __future__ import annotations

import argparse
import importlib
import logging
import sys
from collections.abc import Sequence

from bagbot import __version__
from plugins.errors import BagbotError

EXIT_OK = 0
EXIT_USAGE = 2

#: Command modules, in the order ``--help`` lists them.
COMMAND_MODULES: tuple[str, ...] = (
    "bagbot.cli.learners_cmd",
    "bagbot.cli.demo_cmd",
    "bagbot.cli.train_cmd",
    "bagbot.cli.evaluate_cmd",
    "bagbot.cli.experiment_cmd",
    "bagbot.cli.perceive_cmd",
    "bagbot.cli.dry_run_cmd",
    "bagbot.cli.execute_cmd",
    "bagbot.cli.calibrate_cmd",
)


def build_parser() -> argparse.ArgumentParser:
    """The full argument parser with every command registered."""
    parser = argparse.ArgumentParser(
        prog="bagbot",
        description="A KUKA LBR iiwa 14 learns to bag an object with Pi-learning.",
    )
    parser.add_argument("--version", action="version", version=f"bagbot {__version__}")
    parser.add_argument(
        "-v",
        "--verbose",
        action="count",
        default=0,
        help="log more (-v info, -vv debug)",
    )
    subparsers = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name in COMMAND_MODULES:
        importlib.import_module(name).add_parser(subparsers)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; returns the process exit code."""
    parser = build_parser()
    args = parser.parse_args(argv)
    level = {0: logging.WARNING, 1: logging.INFO}.get(args.verbose, logging.DEBUG)
    logging.basicConfig(level=level, format="%(levelname)s %(name)s: %(message)s")
    if not getattr(args, "func", None):
        parser.print_help()
        return EXIT_USAGE
    try:
        return int(args.func(args) or EXIT_OK)
    except BagbotError as exc:
        print(f"bagbot: error: {exc}", file=sys.stderr)
        return EXIT_USAGE
    except KeyboardInterrupt:
        print("bagbot: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
