"""The run directory: its file names, its creation, and reading its config back.

``config.toml`` (the resolved config), ``meta.json`` (format and bagbot
version), ``steps.jsonl`` (:mod:`bagbot.runlog`), ``checkpoint.json``
(:mod:`bagbot.checkpoint`), and at the end ``learner.json`` and
``summary.json``. A directory of another run format is refused with a clear
error, and nothing in it is overwritten.
"""

from __future__ import annotations

import json
import time
from pathlib import Path

from bagbot import __version__
from bagbot.checkpoint import write_atomic
from bagbot.config import RUN_FORMAT_VERSION, RunConfig
from plugins.errors import ConfigError, StateFileError

CONFIG_NAME = "config.toml"
META_NAME = "meta.json"
SUMMARY_NAME = "summary.json"
LEARNER_NAME = "learner.json"


def create_run_dir(run_dir: Path, config: RunConfig) -> None:
    """Make a fresh run directory with the config and meta files; refuse a non-empty one."""
    run_dir.mkdir(parents=True, exist_ok=True)
    existing = [p.name for p in run_dir.iterdir()]
    if existing:
        raise ConfigError(
            str(run_dir),
            f"run directory is not empty ({', '.join(sorted(existing)[:4])}); use --resume or another --run-dir",
        )
    write_atomic(run_dir / CONFIG_NAME, config.to_toml())
    meta = {
        "format_version": RUN_FORMAT_VERSION,
        "bagbot_version": __version__,
        "created": time.time(),
    }
    write_atomic(run_dir / META_NAME, json.dumps(meta, indent=2))


def load_run_config(run_dir: str | Path) -> RunConfig:
    """The resolved config of a run directory; clear errors for foreign or broken ones."""
    run_dir = Path(run_dir)
    if not run_dir.is_dir():
        raise StateFileError(str(run_dir), "not a run directory")
    meta_path = run_dir / META_NAME
    try:
        meta = json.loads(meta_path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise StateFileError(
            str(meta_path), "missing: not a bagbot run directory"
        ) from None
    except (OSError, ValueError) as exc:
        raise StateFileError(str(meta_path), f"unreadable ({exc})") from None
    if not isinstance(meta, dict) or meta.get("format_version") != RUN_FORMAT_VERSION:
        version = meta.get("format_version") if isinstance(meta, dict) else None
        raise StateFileError(
            str(meta_path),
            f"run format {version!r}; this bagbot reads run format {RUN_FORMAT_VERSION}",
        )
    return RunConfig.load(run_dir / CONFIG_NAME)
