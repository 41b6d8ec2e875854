"""Entry point of the ``bagbot`` command.

Every command lives in its own module exposing ``add_parser(subparsers)``; the
module sets ``func`` on its parser. A :class:`~plugins.errors.BagbotError`
becomes one line on stderr and exit code 2, never a traceback.

Logging: bagbot's own packages log at WARNING (``-v`` INFO, ``-vv`` DEBUG).
Other libraries' records (roslibpy's reconnect warnings, ``warnings.warn``
through ``py.warnings``) and OpenCV's native log stay off the terminal unless
``-v`` is given, so a refused input prints its one line and nothing else. A
reader that goes away (``bagbot ... --json | head``) ends the command quietly
with exit code 141 (128 + SIGPIPE, as a killed writer would). Ctrl-C ends a
command with one line and exit code 130, and SIGTERM the same way with 143
(:mod:`bagbot.cli.interrupts`): ``train`` says how to continue the run.
"""

from __future__ import annotations

import argparse
import errno
import importlib
import logging
import os
import sys
from collections.abc import Sequence

from bagbot import __version__
from bagbot.cli.checks import refuse_empty
from bagbot.cli.interrupts import sigterm_as_interrupt, stopped_how
from plugins.errors import BagbotError

EXIT_OK = 0
EXIT_USAGE = 2
EXIT_BROKEN_PIPE = 141
#: OS errors that say a given path cannot be a path at all: bad input (exit 2).
PATH_ERRNOS = (errno.ENAMETOOLONG, errno.ELOOP)

#: The packages whose log records reach the terminal without -v.
OWN_PACKAGES = frozenset({"bagbot", "motion", "perception", "learners", "plugins"})

#: Command modules, in the order ``--help`` lists them.
COMMAND_MODULES: tuple[str, ...] = (
    "bagbot.cli.learners_cmd",
    "bagbot.cli.demo_cmd",
    "bagbot.cli.train_cmd",
    "bagbot.cli.evaluate_cmd",
    "bagbot.cli.experiment_cmd",
    "bagbot.cli.render_cmd",
    "bagbot.cli.perceive_cmd",
    "bagbot.cli.dry_run_cmd",
    "bagbot.cli.view_cmd",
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
    for command in subparsers.choices.values():
        _verbose_after(command)
    return parser


def _verbose_after(parser: argparse.ArgumentParser) -> None:
    """Take ``-v`` after the command too (``bagbot view -v RUN``).

    Given on both sides, the count after the command is the one used (argparse
    parses a command's flags into their own namespace).
    """
    parser.add_argument(
        "-v",
        "--verbose",
        action="count",
        default=argparse.SUPPRESS,
        help="log more (-v info, -vv debug)",
    )
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for sub in action.choices.values():
                _verbose_after(sub)


class OwnRecords(logging.Filter):
    """Pass only the records of bagbot's own packages (other libraries need -v)."""

    def filter(self, record: logging.LogRecord) -> bool:
        """True for a record of one of :data:`OWN_PACKAGES`."""
        return record.name.partition(".")[0] in OWN_PACKAGES


#: The terminal's handler (stderr), installed when nobody else has one.
_HANDLER = logging.StreamHandler()


def configure_logging(verbose: int) -> None:
    """Route library warnings through logging; show other libraries' records only with -v."""
    level = {0: logging.WARNING, 1: logging.INFO}.get(verbose, logging.DEBUG)
    logging.captureWarnings(True)
    root = logging.getLogger()
    # An embedding program's (or pytest's) handlers and levels stay as they are,
    # as with logging.basicConfig; ours follows -v on every call.
    if not root.handlers or root.handlers == [_HANDLER]:
        root.setLevel(level)
        if not root.handlers:
            _HANDLER.setFormatter(
                logging.Formatter("%(levelname)s %(name)s: %(message)s")
            )
            root.addHandler(_HANDLER)
        for own in _HANDLER.filters[:]:
            _HANDLER.removeFilter(own)
        if not verbose:
            _HANDLER.addFilter(OwnRecords())
    cv2 = sys.modules.get("cv2")
    if cv2 is not None:  # OpenCV logs natively, to stderr, past Python's logging
        levels = cv2.utils.logging
        native = {0: levels.LOG_LEVEL_SILENT, 1: levels.LOG_LEVEL_WARNING}
        levels.setLogLevel(native.get(verbose, levels.LOG_LEVEL_DEBUG))


def _stdout_to_devnull() -> None:
    """After EPIPE, point stdout at /dev/null so the interpreter's last flush is silent."""
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
    except (OSError, ValueError, AttributeError):  # no real file descriptor (tests)
        pass


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; returns the process exit code."""
    try:  # Ctrl-C (or SIGTERM) while the commands are imported is one line too
        with sigterm_as_interrupt():
            return _main(argv)
    except KeyboardInterrupt as exc:
        how, code = stopped_how(exc)
        print(f"bagbot: {how}", file=sys.stderr)
        return code


def _main(argv: Sequence[str] | None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    configure_logging(args.verbose)
    if not getattr(args, "func", None):
        parser.print_help()
        return EXIT_USAGE
    try:
        refuse_empty(args, parser)
        code = int(args.func(args) or EXIT_OK)
        sys.stdout.flush()
        return code
    except BrokenPipeError:
        _stdout_to_devnull()
        return EXIT_BROKEN_PIPE
    except OSError as exc:
        if exc.errno not in PATH_ERRNOS:
            raise
        # a path no file system takes, wherever a command meets it first
        print(f"bagbot: error: {exc.filename}: {exc.strerror}", file=sys.stderr)
        return EXIT_USAGE
    except BagbotError as exc:
        # One line, whatever the message holds (a parser's multi-line report).
        text = "; ".join(part.strip() for part in str(exc).splitlines() if part.strip())
        print(f"bagbot: error: {text}", file=sys.stderr)
        return EXIT_USAGE


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
