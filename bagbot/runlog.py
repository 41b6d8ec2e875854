"""The JSONL step log of a run: one JSON object per line, appended, flushed, fsync'ed.

A line is written whole or not at all as far as a reader is concerned: a
process killed mid-write leaves a *torn* last line (no trailing newline),
which :func:`read_log` reports and resuming cuts off. The checkpoint records
the byte offset and the record count of the log after the step it belongs
to, and the SHA-256 of the bytes before that offset; :func:`check_log_prefix`
proves the log agrees (the offset falls on a line boundary, the lines before
it are records 0..n-1 with that digest, at most one unsaved record follows), so resuming truncates the log to exactly the steps the
checkpoint has seen, never inside a line; the steps after it are re-run
identically (same seeds, same state).
"""

from __future__ import annotations

import hashlib
import json
import logging
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from bagbot import faults
from bagbot.run_errors import RunDirError
from plugins.checks import json_loads
from plugins.errors import StateFileError

log = logging.getLogger(__name__)

LOG_NAME = "steps.jsonl"
NEWLINE = 0x0A


@dataclass(frozen=True)
class LogScan:
    """What a scan of the log found."""

    records: list[dict[str, Any]]
    valid_bytes: int
    torn_bytes: int


@dataclass(frozen=True)
class LogTail:
    """What follows the checkpoint's offset, which resuming removes and re-runs."""

    size: int
    unsaved_records: int
    torn_bytes: int
    dropped_bytes: int


def _read_bytes(path: Path) -> bytes:
    """The log's bytes (b"" when it does not exist); StateFileError when it is no file."""
    try:
        return path.read_bytes()
    except FileNotFoundError:
        return b""
    except IsADirectoryError:
        raise StateFileError(
            str(path), "is a directory, expected the run's JSONL step log (a file)"
        ) from None
    except OSError as exc:
        raise StateFileError(str(path), f"unreadable ({exc.strerror or exc})") from None


def log_size(path: str | Path) -> int:
    """Bytes in the log (0 when it does not exist); StateFileError when it is no file."""
    return len(_read_bytes(Path(path)))


def _parse(path: Path, line: bytes, offset: int) -> dict[str, Any]:
    try:
        record = json_loads(line)
    except ValueError:
        raise StateFileError(
            str(path), f"line at byte {offset} is not a JSON record"
        ) from None
    if not isinstance(record, dict):
        raise StateFileError(str(path), f"line at byte {offset} is not a JSON object")
    return record


def read_log(path: str | Path) -> LogScan:
    """Read every whole line; a torn tail is counted, never parsed."""
    path = Path(path)
    data = _read_bytes(path)
    records: list[dict[str, Any]] = []
    offset = 0
    while offset < len(data):
        end = data.find(b"\n", offset)
        if end < 0:
            break  # no newline: the last write was cut short
        records.append(_parse(path, data[offset:end], offset))
        offset = end + 1
    return LogScan(records, offset, len(data) - offset)


def check_log_prefix(
    path: str | Path, offset: int, records: int, sha256: str | None = None
) -> LogTail:
    """Check the log against a checkpoint's ``offset`` (bytes), ``records`` and ``sha256``.

    Raises StateFileError, changing nothing, when the offset lies past the end
    or inside a line, when the lines before it are not records 0..records-1,
    or when more than one whole record (or anything but a torn line after it)
    follows: such a log was edited or damaged, and cutting it would lose steps.
    """
    path = Path(path)
    data = _read_bytes(path)
    if offset > 0 and not path.exists():  # gone, not short: say so
        raise StateFileError(
            str(path),
            f"missing, where the checkpoint holds {records} records "
            f"({offset} bytes): the log was deleted or moved",
        )
    if offset > len(data):
        raise StateFileError(
            str(path),
            f"is {len(data)} bytes, shorter than the checkpoint's offset {offset}: the log lost steps",
        )
    if offset > 0 and data[offset - 1] != NEWLINE:
        raise StateFileError(
            str(path),
            f"the checkpoint's offset {offset} falls inside a line: the log was edited or damaged",
        )
    lines = data[:offset].split(b"\n")[:-1] if offset else []
    if len(lines) != records:
        raise StateFileError(
            str(path),
            f"holds {len(lines)} lines before byte {offset}; the checkpoint counts {records} records",
        )
    start = 0
    for index, line in enumerate(lines):
        if _parse(path, line, start).get("record") != index:
            raise StateFileError(
                str(path), f"line {index + 1} (byte {start}) is not record {index}"
            )
        start += len(line) + 1
    if sha256 is not None and hashlib.sha256(data[:offset]).hexdigest() != sha256:
        raise StateFileError(
            str(path),
            f"its first {offset} bytes are not the ones the checkpoint saw (SHA-256 differs): "
            "the log was edited or damaged",
        )
    tail = data[offset:]
    whole = tail.count(b"\n")
    if whole > 1 or (whole == 1 and not tail.endswith(b"\n")):
        rest = len(tail) - (tail.rfind(b"\n") + 1)
        raise StateFileError(
            str(path),
            f"holds {whole} whole lines and {rest} bytes more after the checkpoint's "
            f"offset {offset}; a kill leaves at most one unsaved record or one torn line",
        )
    if whole == 1 and _parse(path, tail[:-1], offset).get("record") != records:
        raise StateFileError(
            str(path), f"the line after byte {offset} is not record {records}"
        )
    return LogTail(len(data), whole, 0 if whole else len(tail), len(tail))


class StepLog:
    """Append-only JSONL log with fsync after every record."""

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)
        # The SHA-256 of every byte written so far, which each checkpoint keeps.
        self._sha = hashlib.sha256(_read_bytes(self.path))
        try:
            self._fh = open(self.path, "ab")  # noqa: SIM115 (kept open for the run)
        except OSError as exc:
            raise StateFileError(
                str(self.path), f"cannot open for appending ({exc.strerror or exc})"
            ) from None

    @property
    def sha256(self) -> str:
        """Hex SHA-256 of the log's bytes up to :attr:`offset`."""
        return self._sha.hexdigest()

    @property
    def offset(self) -> int:
        """Current size of the log in bytes (after the last whole record)."""
        return self._fh.tell()

    def append(self, record: dict[str, Any]) -> int:
        """Write one record, flush and fsync; return the new byte offset."""
        line = (
            json.dumps(record, sort_keys=True, separators=(",", ":")) + "\n"
        ).encode()
        half = len(line) // 2
        try:
            self._fh.write(line[:half])
            self._fh.flush()
            faults.reached(f"{LOG_NAME}:half-written")
            self._fh.write(line[half:])
            self._fh.flush()
            faults.reached(f"{LOG_NAME}:written")
            os.fsync(self._fh.fileno())
        except OSError as exc:  # disk full: a torn line, which resuming cuts off
            raise RunDirError(
                str(self.path.parent),
                f"cannot append to {self.path.name} ({exc.strerror or exc}); "
                "the run stopped at its last checkpoint",
            ) from None
        self._sha.update(line)
        faults.reached(f"{LOG_NAME}:synced")
        return self._fh.tell()

    @staticmethod
    def truncate_to(path: str | Path, offset: int) -> int:
        """Cut the log back to ``offset`` bytes, a line boundary; return the bytes dropped."""
        path = Path(path)
        data = _read_bytes(path)
        if offset > len(data) or (offset > 0 and data[offset - 1] != NEWLINE):
            raise StateFileError(
                str(path), f"offset {offset} is not the end of a line: not cut"
            )
        if offset < len(data):
            with open(path, "r+b") as fh:
                fh.truncate(offset)
                fh.flush()
                os.fsync(fh.fileno())
            log.debug("step log %s: cut back to %d bytes", path, offset)
        return len(data) - offset

    def close(self) -> None:
        """Close the file (a failed final flush leaves a torn line, which resuming cuts off)."""
        try:
            self._fh.close()
        except OSError as exc:
            log.debug("step log %s: close failed (%s)", self.path, exc)
