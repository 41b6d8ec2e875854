"""Resuming a killed training run exactly where its last checkpoint left it.

Everything is checked before anything is changed, under the run directory's
lock: the directory is writable, the config and meta files are readable, the
checkpoint fits its schema (:mod:`bagbot.checkpoint_schema`), the log agrees
with the checkpoint's offset and record count
(:func:`bagbot.runlog.check_log_prefix`), and the learner and the world accept
their saved states. Only then is the log cut back to the checkpoint's offset
(the one unsaved record or torn line after it goes, and is re-run) and
training continues; the result equals the uninterrupted run's with the same
seed. A run killed while it was created (no checkpoint yet, an empty log)
starts from step 0.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from bagbot.checkpoint import (
    CHECKPOINT_NAME,
    load_checkpoint,
    remove_stale_temporaries,
)
from bagbot.checkpoint_schema import check_checkpoint
from bagbot.config import RunConfig
from bagbot.run_dir import (
    META_NAME,
    check_directory,
    check_writable,
    keep_config_in_meta,
    load_run_config,
    write_meta,
)
from bagbot.run_lock import RunLock
from bagbot.run_parts import Gate
from bagbot.runlog import (
    LOG_NAME,
    LogTail,
    StepLog,
    check_log_prefix,
    log_size,
    read_log,
)
from bagbot.training import Position, Progress, Totals, Trainer, failures_in_a_row
from plugins.errors import BagbotError, ConfigError, StateFileError

log = logging.getLogger(__name__)

#: Settings a resumed run may change: they steer the operator, not the run.
OPERATOR_SETTINGS = (
    ("real", "yes"),
    ("real", "accept_table_mismatch"),
    ("train", "human_gate"),
)


@dataclass
class Resumed:
    """A trainer restored from its run directory, not yet run, holding the lock."""

    trainer: Trainer
    tail: LogTail
    from_checkpoint: bool

    def describe(self) -> str:
        """One line: where the run continues, and what was dropped to get there."""
        t = self.trainer
        pos = t.position
        text = (
            f"resuming {t.run_dir} at step {pos.steps} of {t.total_steps} "
            f"(record {pos.records})"
        )
        if not self.from_checkpoint:
            text += "; it was stopped while it was created, so it starts from step 0"
        if t.finished():
            text += "; the run is already finished"
        dropped = []
        if self.tail.unsaved_records:
            dropped.append("1 record written after the last checkpoint (re-run now)")
        if self.tail.torn_bytes:
            dropped.append(f"a torn last line ({self.tail.torn_bytes} bytes)")
        if dropped:
            text += "; dropped " + " and ".join(dropped)
        return text


def _check_same_run(saved: RunConfig, given: RunConfig, run_dir: Path) -> None:
    """Refuse a config that differs from the saved one beyond the operator settings."""
    a, b = saved.to_dict(), given.to_dict()
    for section, key in OPERATOR_SETTINGS:
        a[section].pop(key, None)
        b[section].pop(key, None)
    if a != b:
        raise StateFileError(
            str(run_dir),
            "a resumed run keeps its saved config (only --yes, --accept-table-mismatch and the human gate may change)",
        )


def _restore(trainer: Trainer, checkpoint: dict[str, Any], path: Path) -> None:
    """Load the checkpoint's states into the trainer; StateFileError when one is refused."""
    for part, target in (("learner", trainer.learner), ("world", trainer.world)):
        try:
            target.load_state_dict(checkpoint[part])
        except ConfigError:
            raise  # the config no longer fits the run (the physics cell): named by key
        except BagbotError as exc:
            raise StateFileError(str(path), f"{part} state refused: {exc}") from None
        except Exception as exc:  # a plugin learner or world may raise anything
            raise StateFileError(str(path), f"{part} state refused: {exc!r}") from None
    trainer.position = Position(**checkpoint["position"])
    trainer.totals = Totals(**checkpoint["totals"])
    trainer.curve = list(checkpoint["curve"])


def open_resume(
    run_dir: str | Path,
    plugins: Any = None,
    gate: Gate | None = None,
    progress: Progress | None = None,
    config: RunConfig | None = None,
) -> Resumed:
    """Check and restore a stopped run (see module docstring); nothing changes on refusal.

    ``config``: the saved config with only the operator settings
    (:data:`OPERATOR_SETTINGS`) changed; anything else is refused.
    """
    run_dir = Path(run_dir)
    check_directory(run_dir)
    saved = load_run_config(run_dir, unfinished_ok=True)  # before a lock file is made
    if config is None:
        config = saved
    else:
        _check_same_run(saved, config, run_dir)
    check_writable(run_dir)
    lock = RunLock(run_dir, "train").acquire()
    trainer: Trainer | None = None
    try:
        load_run_config(run_dir, unfinished_ok=True)  # unchanged under the lock
        log_path = run_dir / LOG_NAME
        has_checkpoint = (run_dir / CHECKPOINT_NAME).exists()
        if has_checkpoint or log_size(log_path):
            checkpoint = load_checkpoint(run_dir)
            check_checkpoint(checkpoint, config, str(run_dir / CHECKPOINT_NAME))
            offset, records = checkpoint["log_offset"], checkpoint["log_records"]
            digest = checkpoint.get("log_sha256")
        else:  # killed while it was created: no step was taken
            checkpoint, offset, records, digest = None, 0, 0, None
        tail = check_log_prefix(log_path, offset, records, digest)
        trainer = Trainer(config, run_dir, plugins, gate, progress)
        if checkpoint is not None:
            _restore(trainer, checkpoint, run_dir / CHECKPOINT_NAME)
            # failures in a row go on from the log; each stop (at every multiple
            # of the limit) started the count anew, as in the unbroken run
            row = failures_in_a_row(read_log(log_path).records[:records])
            trainer.failed_in_a_row = row % config.train.max_failed_in_a_row
        # Everything was checked: from here on the run directory changes.
        remove_stale_temporaries(run_dir)
        if not (run_dir / META_NAME).exists():
            write_meta(run_dir)
        else:
            keep_config_in_meta(run_dir)
        StepLog.truncate_to(log_path, offset)
        trainer.open_run_dir(fresh=False, lock=lock)
        if checkpoint is None:
            trainer._checkpoint(0)
    except BaseException:
        lock.release(remove=True)  # a refused resume leaves no new lock file behind
        if trainer is not None:
            trainer.close()
        raise
    resumed = Resumed(trainer, tail, checkpoint is not None)
    log.debug("%s", resumed.describe())
    return resumed


def resume(
    run_dir: str | Path,
    plugins: Any = None,
    gate: Gate | None = None,
    progress: Progress | None = None,
    max_records: int | None = None,
    config: RunConfig | None = None,
) -> Trainer:
    """Continue a stopped run exactly where its last checkpoint left it (see :func:`open_resume`)."""
    resumed = open_resume(run_dir, plugins, gate, progress, config)
    resumed.trainer.run(max_records)
    return resumed.trainer
