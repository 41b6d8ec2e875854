"""The JSONL step log of a run: one JSON object per line, appended, flushed, fsync'ed.

A line is written whole or not at all as far as a reader is concerned: a
process killed mid-write leaves a *torn* last line (no trailing newline, or
not valid JSON), which :func:`read_log` reports and :meth:`StepLog.recover`
cuts off. The checkpoint records the byte offset of the log after the step it
belongs to, so resuming truncates the log to exactly the steps the checkpoint
has seen; the steps after it are re-run identically (same seeds, same state).
"""

from __future__ import annotations

import json
import logging
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from plugins.errors import StateFileError

log = logging.getLogger(__name__)

LOG_NAME = "steps.jsonl"


@dataclass(frozen=True)
class LogScan:
    """What a scan of the log found."""

    records: list[dict[str, Any]]
    valid_bytes: int
    torn_bytes: int


def read_log(path: str | Path) -> LogScan:
    """Read every whole line; a torn tail is counted, never parsed."""
    path = Path(path)
    if not path.exists():
        return LogScan([], 0, 0)
    data = path.read_bytes()
    records: list[dict[str, Any]] = []
    offset = 0
    while offset < len(data):
        end = data.find(b"\n", offset)
        if end < 0:
            break  # no newline: the last write was cut short
        line = data[offset:end]
        try:
            record = json.loads(line)
        except ValueError:
            if data.find(b"\n", end + 1) >= 0:
                raise StateFileError(
                    str(path), f"line at byte {offset} is not JSON (not the last line)"
                ) from None
            break
        if not isinstance(record, dict):
            raise StateFileError(
                str(path), f"line at byte {offset} is not a JSON object"
            )
        records.append(record)
        offset = end + 1
    return LogScan(records, offset, len(data) - offset)


class StepLog:
    """Append-only JSONL log with fsync after every record."""

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)
        self._fh = open(self.path, "ab")  # noqa: SIM115 (kept open for the run)

    @property
    def offset(self) -> int:
        """Current size of the log in bytes (after the last whole record)."""
        return self._fh.tell()

    def append(self, record: dict[str, Any]) -> int:
        """Write one record, flush and fsync; return the new byte offset."""
        line = json.dumps(record, sort_keys=True, separators=(",", ":")) + "\n"
        self._fh.write(line.encode("utf-8"))
        self._fh.flush()
        os.fsync(self._fh.fileno())
        return self._fh.tell()

    @staticmethod
    def truncate_to(path: str | Path, offset: int) -> int:
        """Cut the log back to ``offset`` bytes (what the checkpoint saw); return bytes dropped."""
        path = Path(path)
        size = path.stat().st_size if path.exists() else 0
        if offset > size:
            raise StateFileError(
                str(path),
                f"is {size} bytes, shorter than the checkpoint's {offset}: the log lost steps",
            )
        if offset < size:
            with open(path, "r+b") as fh:
                fh.truncate(offset)
                fh.flush()
                os.fsync(fh.fileno())
            log.warning(
                "step log %s: dropped %d bytes written after the last checkpoint",
                path,
                size - offset,
            )
        return size - offset

    def close(self) -> None:
        """Close the file."""
        self._fh.close()
