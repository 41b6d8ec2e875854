"""Atomic checkpoints of a run: write a temporary file, fsync, rename, fsync the directory.

A reader sees either the previous checkpoint or the new one, never a half
file. A checkpoint holds the run-format version, the learner's state dict,
the world's state (generators and hidden bag state), the runner's position
and totals, and the byte offset of the step log it belongs to.
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

from bagbot.config import RUN_FORMAT_VERSION
from plugins.errors import StateFileError

CHECKPOINT_NAME = "checkpoint.json"
KIND = "bagbot-checkpoint"


def _fsync_dir(directory: Path) -> None:
    try:
        fd = os.open(directory, os.O_RDONLY)
    except OSError:  # pragma: no cover (platforms without directory fds)
        return
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def write_atomic(path: str | Path, text: str) -> None:
    """Write ``text`` to ``path`` atomically (tmp + fsync + rename + dir fsync)."""
    path = Path(path)
    tmp = path.with_name(path.name + ".tmp")
    with open(tmp, "w", encoding="utf-8") as fh:
        fh.write(text)
        fh.flush()
        os.fsync(fh.fileno())
    os.replace(tmp, path)
    _fsync_dir(path.parent)


def save_checkpoint(run_dir: str | Path, payload: dict[str, Any]) -> Path:
    """Write the checkpoint of ``run_dir`` atomically."""
    path = Path(run_dir) / CHECKPOINT_NAME
    document = {"kind": KIND, "format_version": RUN_FORMAT_VERSION, **payload}
    write_atomic(path, json.dumps(document, sort_keys=True, separators=(",", ":")))
    return path


def load_checkpoint(run_dir: str | Path) -> dict[str, Any]:
    """Read and check the checkpoint of ``run_dir``; StateFileError if missing or foreign."""
    path = Path(run_dir) / CHECKPOINT_NAME
    if not path.exists():
        raise StateFileError(
            str(path), "no checkpoint: this run directory has nothing to resume"
        )
    try:
        document = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError) as exc:
        raise StateFileError(
            str(path), f"not a readable JSON checkpoint ({exc})"
        ) from None
    if not isinstance(document, dict) or document.get("kind") != KIND:
        raise StateFileError(str(path), "not a bagbot checkpoint")
    version = document.get("format_version")
    if version != RUN_FORMAT_VERSION:
        raise StateFileError(
            str(path),
            f"written by run format {version!r}; this bagbot reads format {RUN_FORMAT_VERSION}",
        )
    for key in ("learner", "world", "position", "log_offset"):
        if key not in document:
            raise StateFileError(str(path), f"missing {key!r}")
    return document
