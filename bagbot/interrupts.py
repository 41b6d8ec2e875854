"""Holding Ctrl-C (and SIGTERM) back while a step is committed (its log record and its checkpoint).

A SIGINT or SIGTERM that arrives inside :func:`deferred_interrupt` is
remembered and delivered when the block ends (to the handler that was in
place: the CLI turns SIGTERM into a KeyboardInterrupt too), so an interrupted run always stops between two
committed steps: nothing to re-run, no temporary file left. Outside the main
thread (where Python delivers no signals) the block runs unchanged.
"""

from __future__ import annotations

import signal
import threading
from collections.abc import Iterator
from contextlib import contextmanager
from types import FrameType
from typing import Any

#: The signals held back: Ctrl-C, and the polite kill of a scheduler or systemd.
HELD = (signal.SIGINT, signal.SIGTERM)


@contextmanager
def deferred_interrupt() -> Iterator[None]:
    """Run the block with SIGINT and SIGTERM held; re-deliver the first that came at the end."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    caught: list[tuple[int, FrameType | None]] = []

    def hold(signum: int, frame: FrameType | None) -> None:
        caught.append((signum, frame))

    previous: dict[int, Any] = {}
    try:
        for signum in HELD:  # one at a time: each installed is restored below
            previous[signum] = signal.signal(signum, hold)
        yield
    finally:
        for signum, handler in previous.items():
            # None: a handler not set from Python; the default is the nearest
            signal.signal(signum, signal.SIG_DFL if handler is None else handler)
        if caught:
            signum, frame = caught[0]  # the first stop asked for decides
            handler = previous[signum]
            if callable(handler):
                handler(signum, frame)  # SIGINT's default raises KeyboardInterrupt
            elif handler == signal.SIG_DFL:
                signal.raise_signal(signum)


def worker_signals() -> None:
    """A pool worker's initializer: SIGTERM kills it, as by default.

    A forked worker inherits the CLI's SIGTERM handler (:mod:`bagbot.cli.interrupts`);
    with it, a SIGTERM to the process group would end only the task at hand and
    the worker would take the next one. The parent handles the stop.
    """
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
