"""The run directory's lock: one writer at a time, a stale lock never blocks.

``bagbot train``, ``train --resume`` and ``bagbot evaluate`` hold an
exclusive ``fcntl.flock`` on the file ``lock`` in the run directory for as
long as they use it; the file holds the holder's pid and command, so a second
process is refused with one line naming them. The kernel drops a flock when
its process ends, however it ends, so a lock file left by a killed process
(a *stale* lock) does not block the next one, which rewrites the pid.
"""

from __future__ import annotations

import errno
import fcntl
import logging
import os
from pathlib import Path

from bagbot import faults
from bagbot.run_errors import RunDirError, RunLockedError

log = logging.getLogger(__name__)

LOCK_NAME = "lock"


def read_holder(path: Path) -> tuple[int | None, str | None]:
    """The pid and command written in a lock file (None, None when unreadable)."""
    try:
        words = path.read_text(encoding="utf-8").split()
    except (OSError, UnicodeDecodeError):
        return None, None
    pid = int(words[0]) if words and words[0].isdigit() else None
    command = words[1] if len(words) > 1 else None
    return pid, command


def lock_holder(run_dir: Path) -> tuple[int | None, str | None] | None:
    """(pid, command) of the live process holding ``run_dir``'s lock, or None when nobody holds it."""
    path = Path(run_dir) / LOCK_NAME
    try:
        fd = os.open(path, os.O_RDONLY)
    except OSError:
        return None
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError as exc:
        if exc.errno in (errno.EWOULDBLOCK, errno.EAGAIN, errno.EACCES):
            return read_holder(path)
        return None
    else:
        fcntl.flock(fd, fcntl.LOCK_UN)
        return None
    finally:
        os.close(fd)


class RunLock:
    """An exclusive lock on one run directory (see module docstring)."""

    def __init__(self, run_dir: str | Path, command: str) -> None:
        self.run_dir = Path(run_dir)
        self.path = self.run_dir / LOCK_NAME
        self.command = command
        self.created = False
        self._wrote = False
        self._fd: int | None = None

    @property
    def held(self) -> bool:
        """True while this object holds the lock."""
        return self._fd is not None

    def acquire(self, read_only: bool = False) -> RunLock:
        """Take the lock or raise :class:`RunLockedError` naming the holder.

        ``read_only``: a reader (evaluate) in a directory it cannot write
        locks the existing lock file without writing its pid, or goes
        unlocked when there is none (nobody can write there either).
        """
        existed = self.path.exists()
        try:
            fd = os.open(self.path, os.O_RDWR | os.O_CREAT, 0o644)
        except OSError as exc:
            if read_only and exc.errno in (errno.EACCES, errno.EPERM, errno.EROFS):
                return self._acquire_read_only()
            raise RunDirError(
                str(self.run_dir), f"cannot open its lock file ({exc.strerror or exc})"
            ) from None
        self.created = not existed
        self._lock(fd)
        os.ftruncate(fd, 0)
        os.write(fd, f"{os.getpid()} {self.command}\n".encode())
        self._wrote = True
        faults.reached("lock:acquired")
        log.debug("locked %s (pid %d, %s)", self.run_dir, os.getpid(), self.command)
        return self

    def _acquire_read_only(self) -> RunLock:
        try:
            fd = os.open(self.path, os.O_RDONLY)
        except OSError:
            log.debug("%s: read-only and no lock file; reading unlocked", self.run_dir)
            return self
        self._lock(fd)
        return self

    def _lock(self, fd: int) -> None:
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError as exc:
            os.close(fd)
            if exc.errno in (errno.EWOULDBLOCK, errno.EAGAIN, errno.EACCES):
                pid, command = read_holder(self.path)
                raise RunLockedError(str(self.run_dir), pid, command) from None
            raise RunDirError(
                str(self.run_dir), f"cannot lock it ({exc.strerror or exc})"
            ) from None
        self._fd = fd

    def release(self, remove: bool = False) -> None:
        """Drop the lock; ``remove`` also deletes the lock file this lock created."""
        if self._fd is None:
            return
        if remove and self.created:
            self.path.unlink(missing_ok=True)
        elif self._wrote:
            os.ftruncate(self._fd, 0)  # no pid of an ended process left behind
        fcntl.flock(self._fd, fcntl.LOCK_UN)
        os.close(self._fd)
        self._fd = None
