"""Atomic checkpoints of a run: write a temporary file, fsync, rename, fsync the directory.

A reader sees either the previous checkpoint or the new one, never a half
file. A checkpoint holds the run-format version, the learner's state dict,
the world's state (generators and hidden bag state), the runner's position
and totals, the learning curve, and the byte offset and record count of the
step log it belongs to; :mod:`bagbot.checkpoint_schema` checks every field.

Temporary files are named ``.<name>.<random>.tmp`` by :func:`tempfile.mkstemp`
in the target's directory, so two writers can never share one, and a write
that fails or is interrupted (Ctrl-C) removes its own. Only a SIGKILL can
leave one; the next process that holds the run's lock removes it
(:func:`remove_stale_temporaries`).
"""

from __future__ import annotations

import json
import logging
import os
import tempfile
from pathlib import Path
from typing import Any

from bagbot import faults
from bagbot.config import RUN_FORMAT_VERSION, is_run_format
from bagbot.run_errors import RunDirError
from plugins.checks import json_loads
from plugins.errors import StateFileError
from plugins.files import fsync_dir

log = logging.getLogger(__name__)

CHECKPOINT_NAME = "checkpoint.json"
KIND = "bagbot-checkpoint"
TMP_SUFFIX = ".tmp"


def _write_error(path: Path, exc: OSError) -> RunDirError:
    """A failed write (disk full, permissions) as one line naming the file."""
    return RunDirError(
        str(path.parent), f"cannot write {path.name} ({exc.strerror or exc})"
    )


def is_temporary(name: str) -> bool:
    """True for the name of a temporary file :func:`write_atomic` makes."""
    return name.startswith(".") and name.endswith(TMP_SUFFIX)


def write_atomic(path: str | Path, text: str) -> None:
    """Write ``text`` to ``path`` atomically (unique tmp + fsync + rename + dir fsync)."""
    path = Path(path)
    data = text.encode("utf-8")
    try:
        fd, tmp_name = tempfile.mkstemp(
            prefix=f".{path.name}.", suffix=TMP_SUFFIX, dir=path.parent
        )
    except OSError as exc:
        raise _write_error(path, exc) from None
    point = path.name
    try:
        os.fchmod(fd, 0o644)  # as an ordinary open() would make it, not mkstemp's 0600
        with os.fdopen(fd, "wb") as fh:
            faults.reached(f"{point}:tmp-created")
            fh.write(data[: len(data) // 2])
            fh.flush()
            faults.reached(f"{point}:half-written")
            fh.write(data[len(data) // 2 :])
            fh.flush()
            os.fsync(fh.fileno())
        faults.reached(f"{point}:written")
        os.replace(tmp_name, path)
    except BaseException as exc:  # an error or Ctrl-C: leave no temporary file behind
        Path(tmp_name).unlink(missing_ok=True)
        if isinstance(exc, OSError):
            raise _write_error(path, exc) from None
        raise
    faults.reached(f"{point}:renamed")
    fsync_dir(path.parent)
    faults.reached(f"{point}:dir-synced")


def remove_stale_temporaries(run_dir: Path) -> list[str]:
    """Delete temporary files a killed writer left; call only while holding the run's lock."""
    removed = []
    for entry in run_dir.iterdir():
        if is_temporary(entry.name) and entry.is_file():
            entry.unlink(missing_ok=True)
            removed.append(entry.name)
    if removed:
        log.debug("removed temporary files of a killed run: %s", ", ".join(removed))
    return removed


def save_checkpoint(run_dir: str | Path, payload: dict[str, Any]) -> Path:
    """Write the checkpoint of ``run_dir`` atomically."""
    path = Path(run_dir) / CHECKPOINT_NAME
    document = {"kind": KIND, "format_version": RUN_FORMAT_VERSION, **payload}
    write_atomic(path, json.dumps(document, sort_keys=True, separators=(",", ":")))
    return path


def load_checkpoint(run_dir: str | Path) -> dict[str, Any]:
    """Read the checkpoint of ``run_dir``: StateFileError if missing, not JSON or foreign.

    Its fields are checked by :func:`bagbot.checkpoint_schema.check_checkpoint`.
    """
    path = Path(run_dir) / CHECKPOINT_NAME
    if not path.exists():
        raise StateFileError(
            str(path), "no checkpoint: this run directory has nothing to resume"
        )
    try:
        document = json_loads(path.read_bytes().decode("utf-8"))
    except (OSError, ValueError) as exc:
        reason = getattr(exc, "strerror", None) or exc
        raise StateFileError(
            str(path), f"not a readable JSON checkpoint ({reason})"
        ) from None
    if not isinstance(document, dict) or document.get("kind") != KIND:
        raise StateFileError(str(path), "not a bagbot checkpoint")
    version = document.get("format_version")
    if not is_run_format(version):
        raise StateFileError(
            str(path),
            f"written by run format {version!r}; this bagbot reads format {RUN_FORMAT_VERSION}",
        )
    return document
