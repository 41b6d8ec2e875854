"""Errors of a run as a whole: its directory not a directory, not writable, in use; its executions failing.

Damaged files inside it (checkpoint, log, config) raise
:class:`~plugins.errors.StateFileError` naming the file; a fresh start into a
directory that holds something raises :class:`~plugins.errors.ConfigError`.
"""

from __future__ import annotations

from plugins.errors import BagbotError


class RunDirError(BagbotError):
    """The run directory cannot be used.

    Attributes:
        path: The run directory.
        reason: What is wrong with it.
    """

    def __init__(self, path: str, reason: str) -> None:
        self.path = path
        self.reason = reason
        super().__init__(f"run directory {path}: {reason}")


class RunLockedError(RunDirError):
    """Another process holds the run directory's lock.

    Attributes:
        pid: The holder's process id (None when it has not written it yet).
        command: What the holder runs ("train", "evaluate"), if known.
    """

    def __init__(self, path: str, pid: int | None, command: str | None) -> None:
        self.pid = pid
        self.command = command
        who = (
            f"pid {pid}" if pid is not None else "another process (pid not yet written)"
        )
        doing = f" ({command})" if command else ""
        super().__init__(
            path, f"in use by {who}{doing}; wait for it to end or stop it first"
        )


class RunStoppedError(BagbotError):
    """Training stopped: ``train.max_failed_in_a_row`` executions in a row failed.

    Every record is logged and checkpointed first, so ``bagbot train
    --resume`` continues the run once the cause is fixed (``bagbot train``
    prints that command, with the flags the run needs). A motion the operator
    declined is no failure of the cell and does not count.

    Attributes:
        path: The run directory ("" for a run without one).
        failures: How many executions in a row failed.
        limit: The run's ``train.max_failed_in_a_row``.
        last_message: The last failure's message.
        row: Which run of a ``bagbot experiment`` stopped ("" outside one).
    """

    def __init__(
        self, path: str, failures: int, limit: int, last_message: str, row: str = ""
    ) -> None:
        self.path = path
        self.failures = int(failures)
        self.limit = int(limit)
        self.last_message = last_message
        self.row = row
        where = f"{row}: " if row else ""
        super().__init__(
            f"{where}training stopped: {failures} executions in a row failed "
            f"(train.max_failed_in_a_row = {limit}); the last: {last_message}"
        )
