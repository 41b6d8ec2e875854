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

    previous = {signum: signal.signal(signum, hold) for signum in HELD}
    try:
        yield
    finally:
        for signum, handler in previous.items():
            signal.signal(signum, handler)
        if caught:
            signum, frame = caught[0]
            handler = previous[signum]
            if callable(handler):
                handler(signum, frame)  # SIGINT's default raises KeyboardInterrupt
            elif handler == signal.SIG_DFL:
                signal.raise_signal(signum)
