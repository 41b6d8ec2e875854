"""The run directory: its file names, its creation, and reading its config back.

``config.toml`` (the resolved config), ``meta.json`` (format and bagbot
version), ``steps.jsonl`` (:mod:`bagbot.runlog`), ``checkpoint.json``
(:mod:`bagbot.checkpoint`), ``lock`` (:mod:`bagbot.run_lock`), and at the
end ``learner.json`` and ``summary.json``.

A fresh run is created under the lock in this order: ``config.toml``,
``meta.json``, an empty ``steps.jsonl``, the checkpoint of step 0. A process
killed on the way leaves either a directory holding only the lock (and maybe
a temporary file), which a fresh start accepts, or one with ``config.toml``,
which ``--resume`` continues from step 0; nobody has to delete anything. A
directory of another run format, a file where the directory should be, or a
directory that cannot be written is refused with a clear error, and nothing
in it is changed.
"""

from __future__ import annotations

import hashlib
import json
import logging
import os
import tempfile
import time
import tomllib
from pathlib import Path

from bagbot import __version__
from bagbot.checkpoint import is_temporary, remove_stale_temporaries, write_atomic
from bagbot.config import RUN_FORMAT_VERSION, RunConfig, is_run_format
from bagbot.run_errors import RunDirError
from bagbot.run_lock import LOCK_NAME, RunLock, lock_holder
from plugins.checks import json_loads, shown, toml_loads
from plugins.errors import ConfigError, StateFileError

log = logging.getLogger(__name__)

CONFIG_NAME = "config.toml"
META_NAME = "meta.json"
SUMMARY_NAME = "summary.json"
LEARNER_NAME = "learner.json"


def make_directory(run_dir: Path) -> None:
    """Create ``run_dir`` (and its parents); RunDirError when a file is in the way."""
    if run_dir.exists() and not run_dir.is_dir():
        raise RunDirError(str(run_dir), "is a file, expected a directory")
    try:
        run_dir.mkdir(parents=True, exist_ok=True)
    except (FileExistsError, NotADirectoryError):
        raise RunDirError(
            str(run_dir), "a parent of it is a file, expected directories"
        ) from None
    except OSError as exc:
        raise RunDirError(
            str(run_dir), f"cannot be created ({exc.strerror or exc})"
        ) from None


def check_directory(run_dir: Path) -> None:
    """Refuse a path that is not an existing directory (StateFileError)."""
    if not run_dir.exists():
        raise StateFileError(str(run_dir), "not a run directory (it does not exist)")
    if not run_dir.is_dir():
        raise StateFileError(str(run_dir), "not a run directory (it is a file)")


def check_writable(run_dir: Path) -> None:
    """Create and remove a probe file: refuse a directory that cannot be written, before any write."""
    try:
        fd, name = tempfile.mkstemp(prefix=".probe.", suffix=".tmp", dir=run_dir)
    except OSError as exc:
        raise RunDirError(
            str(run_dir),
            f"cannot be written ({exc.strerror or exc}); nothing was changed",
        ) from None
    os.close(fd)
    os.unlink(name)


def contents(run_dir: Path) -> list[str]:
    """The entries of ``run_dir`` other than its lock and temporary files."""
    try:
        names = [p.name for p in run_dir.iterdir()]
    except OSError as exc:
        raise RunDirError(
            str(run_dir), f"cannot be read ({exc.strerror or exc})"
        ) from None
    return sorted(n for n in names if n != LOCK_NAME and not is_temporary(n))


def _refuse_non_empty(run_dir: Path, under_lock: bool = False) -> None:
    """ConfigError when ``run_dir`` holds anything (``under_lock``: this process holds its lock)."""
    existing = contents(run_dir)
    if not existing:
        return
    if CONFIG_NAME in existing and not under_lock:
        holder = lock_holder(run_dir)
        if holder is not None:  # a run is being made or trained there now
            pid, command = holder
            who = f"pid {pid}" if pid is not None else "another process"
            doing = f" ({command})" if command else ""
            raise ConfigError(
                str(run_dir),
                f"run directory is in use by {who}{doing}, which holds a run there: "
                "use another --run-dir",
            )
        hint = f"it holds a run: continue it with --resume {run_dir}, or use another --run-dir"
    else:
        hint = "use another --run-dir"
    raise ConfigError(
        str(run_dir),
        f"run directory is not empty ({', '.join(existing[:4])}); {hint}",
    )


def create_run_dir(run_dir: Path, config: RunConfig, command: str = "train") -> RunLock:
    """Make a fresh run directory with the config and meta files; return its held lock.

    A directory that holds anything but a lock and temporary files (which a
    killed creation leaves) is refused, and so is one another process holds.
    """
    make_directory(run_dir)
    _refuse_non_empty(run_dir)  # before the lock file: never leave one in a foreign dir
    check_writable(run_dir)
    lock = RunLock(run_dir, command).acquire()
    try:
        # again under the lock: another start may have won (and let it go)
        _refuse_non_empty(run_dir, under_lock=True)
        remove_stale_temporaries(run_dir)
        write_atomic(run_dir / CONFIG_NAME, config.to_toml())
        write_meta(run_dir)
    except BaseException:
        lock.release()
        raise
    return lock


def keep_config_in_meta(run_dir: Path) -> None:
    """Add the config's SHA-256 and table to the ``meta.json`` of a run made before it kept them.

    From the resume on, a hand edit of that run's config is refused as well.
    """
    path = run_dir / META_NAME
    meta = json_loads(path.read_bytes().decode("utf-8"))
    if "config_sha256" in meta:
        return
    raw = (run_dir / CONFIG_NAME).read_bytes()
    meta["config_sha256"] = hashlib.sha256(raw).hexdigest()
    meta["config"] = toml_loads(raw.decode("utf-8"))
    write_atomic(path, json.dumps(meta, indent=2))


def write_meta(run_dir: Path) -> None:
    """Write ``meta.json``: run format, bagbot version, creation time, and the config it starts with.

    The config (``config.toml``, written before) is kept as its SHA-256 and
    its table, so a config edited by hand afterwards is refused by name
    (:func:`load_run_config`): the run's records were made with the first.
    """
    raw = (run_dir / CONFIG_NAME).read_bytes()
    meta = {
        "format_version": RUN_FORMAT_VERSION,
        "bagbot_version": __version__,
        "created": time.time(),
        "config_sha256": hashlib.sha256(raw).hexdigest(),
        "config": toml_loads(raw.decode("utf-8")),
    }
    write_atomic(run_dir / META_NAME, json.dumps(meta, indent=2))


def is_unfinished_creation(run_dir: Path) -> bool:
    """True for a run killed between writing ``config.toml`` and ``meta.json``."""
    return (
        (run_dir / LOCK_NAME).is_file()
        and (run_dir / CONFIG_NAME).is_file()
        and not (run_dir / META_NAME).exists()
    )


def _check_meta(run_dir: Path) -> dict:
    """The run's ``meta.json``; StateFileError when it is missing, broken or of another format."""
    meta_path = run_dir / META_NAME
    try:
        meta = json_loads(meta_path.read_bytes().decode("utf-8"))
    except FileNotFoundError:
        if (run_dir / LOCK_NAME).is_file() and not contents(run_dir):
            raise StateFileError(
                str(meta_path),
                "missing: the run was stopped before its config was written; "
                f"start it again with --run-dir {run_dir}",
            ) from None
        raise StateFileError(
            str(meta_path), "missing: not a bagbot run directory"
        ) from None
    except (OSError, ValueError) as exc:
        reason = getattr(exc, "strerror", None) or exc
        raise StateFileError(str(meta_path), f"unreadable ({reason})") from None
    if not isinstance(meta, dict) or not is_run_format(meta.get("format_version")):
        version = meta.get("format_version") if isinstance(meta, dict) else None
        raise StateFileError(
            str(meta_path),
            f"run format {version!r}; this bagbot reads run format {RUN_FORMAT_VERSION}",
        )
    return meta


def _flat(table: dict, prefix: str = "") -> dict[str, object]:
    """``{"physics.timestep_s": 0.002, ...}`` of a nested table."""
    out: dict[str, object] = {}
    for key, value in table.items():
        if isinstance(value, dict):
            out.update(_flat(value, f"{prefix}{key}."))
        else:
            out[f"{prefix}{key}"] = value
    return out


def _check_unchanged(path: Path, raw: bytes, data: dict, meta: dict) -> None:
    """StateFileError naming the keys when ``config.toml`` is not the one the run started with.

    A run made before meta.json kept its config (no ``config_sha256``) is taken.
    """
    digest = meta.get("config_sha256")
    if digest is None or hashlib.sha256(raw).hexdigest() == digest:
        return
    before = meta.get("config")
    if not isinstance(before, dict):
        raise StateFileError(
            str(path),
            "changed since the run started (its SHA-256 differs from meta.json's, "
            "which holds no table to name the keys by): restore it, or start a new run",
        )
    old, now = _flat(before), _flat(data)
    keys = [
        key
        for key in sorted(set(old) | set(now))
        if old.get(key, _MISSING) != now.get(key, _MISSING)
    ]
    changed = [
        f"{key} {shown(old[key]) if key in old else '(unset)'} -> "
        f"{shown(now[key]) if key in now else '(unset)'}"
        for key in keys
    ]
    if not changed:
        return  # comments or layout only: the run's config is the same
    if all(key in LINK_KEYS for key in keys):
        # where the robot is reached changes nothing the records were made with
        note = (str(path), tuple(changed))
        if note not in _LINK_EDITS_LOGGED:  # a resume reads the config more than once
            _LINK_EDITS_LOGGED.add(note)
            log.warning(
                "%s: the robot's address changed since the run started (%s); taken",
                path,
                "; ".join(changed),
            )
        return
    raise StateFileError(
        str(path),
        f"changed since the run started ({'; '.join(changed)}); its records were made with the "
        "config it started with: restore it, or start a new run with --config",
    )


_MISSING = object()
_LINK_EDITS_LOGGED: set[tuple[str, tuple[str, ...]]] = set()

#: The run config's keys that say where the robot is reached, and how securely
#: (not whether: ``real.insecure`` is not one of them). A hand edit of these
#: alone is taken at a resume: a robot PC's new address changes nothing the
#: records were made with.
LINK_KEYS = (
    "real.host",
    "real.port",
    "real.gripper_port",
    "real.tunnel",
    "real.ca_file",
)


def load_run_config(run_dir: str | Path, unfinished_ok: bool = False) -> RunConfig:
    """The resolved config of a run directory; clear errors for foreign or broken ones.

    ``unfinished_ok``: accept a run killed before its ``meta.json`` was written.
    """
    run_dir = Path(run_dir)
    check_directory(run_dir)
    meta = None
    if not (unfinished_ok and is_unfinished_creation(run_dir)):
        meta = _check_meta(run_dir)
    path = run_dir / CONFIG_NAME
    try:
        raw = path.read_bytes()
        text = raw.decode("utf-8")
        data = toml_loads(text)
    except FileNotFoundError:
        raise StateFileError(str(path), "missing: the run's config is gone") from None
    except UnicodeDecodeError as exc:
        raise StateFileError(
            str(path),
            f"not UTF-8 text (byte {exc.start}); expected the run's TOML config",
        ) from None
    except tomllib.TOMLDecodeError as exc:
        raise StateFileError(str(path), f"not valid TOML ({exc})") from None
    except OSError as exc:
        raise StateFileError(str(path), f"unreadable ({exc.strerror or exc})") from None
    if meta is not None:
        _check_unchanged(path, raw, data, meta)
    return RunConfig.from_mapping(data, str(path))
