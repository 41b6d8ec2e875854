"""SIGTERM handled as Ctrl-C is: every command stops the same way, and says so.

A run stopped by ``kill``, systemd or a batch scheduler (SIGTERM) must leave
the run directory as a Ctrl-C does (the checkpoint, the log and the lock are
already safe under a KeyboardInterrupt at any instant) and must say how to
go on. So while a command runs, SIGTERM raises :class:`Terminated`, a
KeyboardInterrupt; the exit code is 143 (128 + SIGTERM) where Ctrl-C's is 130.
(``bagbot view``'s server takes either as its stop and exits 0.) A SIGTERM the
caller set to be ignored stays ignored.
"""

from __future__ import annotations

import contextlib
import signal
import sys
import threading
from collections.abc import Iterator
from types import FrameType

EXIT_INTERRUPTED = 130
EXIT_TERMINATED = 128 + int(signal.SIGTERM)


class Terminated(KeyboardInterrupt):
    """The process got SIGTERM (raised where it was, as Ctrl-C's KeyboardInterrupt is)."""


def _raise_terminated(signum: int, frame: FrameType | None) -> None:
    raise Terminated()


@contextlib.contextmanager
def sigterm_as_interrupt() -> Iterator[None]:
    """While in the block, SIGTERM raises :class:`Terminated`; the old handler is put back after."""
    if (
        threading.current_thread() is not threading.main_thread()
        or signal.getsignal(signal.SIGTERM) == signal.SIG_IGN
    ):
        # only the main thread may set handlers (a command run from a thread),
        # and a SIGTERM the caller ignores (nohup, a supervisor) stays ignored
        yield
        return
    previous = signal.signal(signal.SIGTERM, _raise_terminated)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)


def stopped_how(exc: KeyboardInterrupt) -> tuple[str, int]:
    """("interrupted", 130) for Ctrl-C, ("terminated", 143) for SIGTERM."""
    if isinstance(exc, Terminated):
        return "terminated", EXIT_TERMINATED
    return "interrupted", EXIT_INTERRUPTED


def view_exit_code(stopped_by: KeyboardInterrupt | None, code: int = 0) -> int:
    """The exit code of a command whose view server was stopped by ``stopped_by``.

    Ctrl+C and the page's Stop button are the documented ways to end a view:
    ``code``. A SIGTERM is reported as one (143), as every command reports it.
    """
    if isinstance(stopped_by, Terminated):
        print("bagbot: terminated", file=sys.stderr)
        return EXIT_TERMINATED
    return code
