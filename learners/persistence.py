"""Saving and loading learners as JSON documents, atomically.

A saved learner is one JSON object::

    {"schema": "bagbot.learner", "schema_version": 1, "learner": "pi-learning",
     "hyperparameters": {...}, "state": {...}}

``hyperparameters`` are what the factory is called with to rebuild the
learner (a learner's ``hyperparameters`` attribute, if it has one), ``state``
is its ``state_dict()``: tables, counts and the generator state, so a loaded
learner continues exactly where the saved one stopped. Files are written to a
temporary file in the same directory, flushed to disk and renamed over the
target, so a crash never leaves a half-written file.
"""

from __future__ import annotations

import json
import logging
import os
import tempfile
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

from learners.errors import LearnerSaveError
from plugins.checks import json_loads
from plugins.errors import BagbotError, StateFileError
from plugins.files import fsync_dir
from plugins.learner import Learner
from plugins.registry import Registry

log = logging.getLogger(__name__)

SCHEMA = "bagbot.learner"
SCHEMA_VERSION = 1
MEMORY = "<memory>"

#: A registry of learner factories, or one factory.
FactorySource = Registry[Any] | Callable[..., Learner]


def hyperparameters_of(learner: Learner) -> dict[str, Any]:
    """The learner's ``hyperparameters`` mapping, or {} when it has none."""
    params = getattr(learner, "hyperparameters", None)
    return dict(params) if isinstance(params, Mapping) else {}


def to_document(learner: Learner) -> dict[str, Any]:
    """The JSON-ready document of ``learner``."""
    return {
        "schema": SCHEMA,
        "schema_version": SCHEMA_VERSION,
        "learner": learner.name,
        "hyperparameters": hyperparameters_of(learner),
        "state": learner.state_dict(),
    }


def dumps(learner: Learner) -> str:
    """The learner as JSON text (no NaN or infinity allowed)."""
    try:
        return json.dumps(to_document(learner), allow_nan=False, indent=1)
    except (TypeError, ValueError) as exc:
        raise LearnerSaveError(
            MEMORY, f"state of {learner.name!r} is not JSON data: {exc}"
        ) from exc


def loads(text: str | bytes, source: FactorySource, path: str = MEMORY) -> Learner:
    """Rebuild a learner from :func:`dumps` text.

    Args:
        text: The JSON document.
        source: A learner Registry (the file's learner name picks the factory)
            or a single factory (the file must name the learner it builds).
        path: Shown in errors.

    Raises:
        StateFileError: not JSON, not a bagbot learner document, a newer
            schema, another learner, or a state the learner rejects.
    """
    try:
        document = json_loads(text)
    except ValueError as exc:  # JSONDecodeError, UnicodeDecodeError, too deep
        raise StateFileError(path, f"not valid JSON ({exc})") from exc
    return from_document(document, source, path)


def from_document(document: Any, source: FactorySource, path: str = MEMORY) -> Learner:
    """Rebuild a learner from a parsed document (see :func:`loads`)."""
    if not isinstance(document, dict):
        raise StateFileError(path, "not a bagbot learner file (expected a JSON object)")
    schema = document.get("schema")
    if schema != SCHEMA:
        raise StateFileError(
            path, f"not a bagbot learner file (schema {schema!r}, expected {SCHEMA!r})"
        )
    version = document.get("schema_version")
    if not isinstance(version, int) or isinstance(version, bool) or version < 1:
        raise StateFileError(path, f"schema_version {version!r} is not an integer >= 1")
    if version > SCHEMA_VERSION:
        raise StateFileError(
            path,
            f"schema_version {version} is newer than this bagbot reads "
            f"({SCHEMA_VERSION}); upgrade bagbot",
        )
    name = document.get("learner")
    params = document.get("hyperparameters")
    if not isinstance(name, str) or not name:
        raise StateFileError(path, f"learner name {name!r} is not a non-empty string")
    if not isinstance(params, dict):
        raise StateFileError(path, "hyperparameters must be a JSON object")
    if "state" not in document:
        raise StateFileError(path, "no state in the file")
    learner = _build(name, params, source, path)
    try:
        learner.load_state_dict(document["state"])
    except StateFileError as exc:
        raise StateFileError(path, exc.reason) from exc
    except BagbotError as exc:
        raise StateFileError(path, f"state rejected by {name!r}: {exc}") from exc
    except (KeyError, TypeError, ValueError, IndexError) as exc:
        raise StateFileError(path, f"state rejected by {name!r}: {exc!r}") from exc
    return learner


def _build(
    name: str, params: dict[str, Any], source: FactorySource, path: str
) -> Learner:
    """Call the right factory with the saved hyperparameters."""
    if isinstance(source, Registry):
        if name not in source:
            known = ", ".join(source.names()) or "(none)"
            raise StateFileError(
                path, f"it holds learner {name!r}, which is not registered ({known})"
            )
        factory = source.get(name)
    else:
        factory = source
        own = getattr(factory, "name", None)
        if isinstance(own, str) and own and own != name:
            raise StateFileError(path, f"it holds learner {name!r}, not {own!r}")
    try:
        learner = factory(**params)
    except (BagbotError, TypeError) as exc:
        raise StateFileError(
            path, f"hyperparameters rejected by {name!r}: {exc}"
        ) from exc
    if learner.name != name:
        raise StateFileError(path, f"it holds learner {name!r}, not {learner.name!r}")
    return learner


def save_learner(learner: Learner, path: str | Path) -> Path:
    """Write ``learner`` to ``path`` atomically (temp file, fsync, rename)."""
    path = Path(path)
    text = dumps(learner)
    parent = path.parent if str(path.parent) else Path(".")
    try:
        fd, tmp_name = tempfile.mkstemp(
            prefix=f".{path.name}.", suffix=".tmp", dir=parent
        )
    except OSError as exc:
        raise LearnerSaveError(str(path), exc.strerror or str(exc)) from exc
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as handle:
            handle.write(text)
            handle.flush()
            os.fsync(handle.fileno())
        os.replace(tmp_name, path)
    except BaseException as exc:  # an error or Ctrl-C: leave no temporary file behind
        Path(tmp_name).unlink(missing_ok=True)
        if isinstance(exc, OSError):
            raise LearnerSaveError(str(path), exc.strerror or str(exc)) from exc
        raise
    fsync_dir(parent)
    log.debug("saved learner %s to %s", learner.name, path)
    return path


def load_learner(path: str | Path, source: FactorySource) -> Learner:
    """Read a learner saved by :func:`save_learner` (see :func:`loads`)."""
    path = Path(path)
    try:
        data = path.read_bytes()
    except FileNotFoundError:
        raise StateFileError(str(path), "no such file") from None
    except OSError as exc:
        raise StateFileError(str(path), exc.strerror or str(exc)) from exc
    return loads(data, source, path=str(path))
