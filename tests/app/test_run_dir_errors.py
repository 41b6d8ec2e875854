"""Damaged or unusable run directories: one line, exit code 2, no traceback, nothing changed."""

import json
import math
import os
import sys
from pathlib import Path

import pytest

from bagbot import training
from bagbot.checkpoint import CHECKPOINT_NAME
from bagbot.cli.main import main
from bagbot.runlog import LOG_NAME

sys.path.insert(0, str(Path(__file__).parent))
from kill_helpers import read_only

QUICK = ["--observer", "oracle", "--planning", "skip", "--steps-per-state", "4"]


def snapshot(root: Path) -> dict[str, bytes | str]:
    """Every entry under ``root`` and its bytes (directories as a marker)."""
    out: dict[str, bytes | str] = {}
    for path in sorted(root.rglob("*")):
        key = str(path.relative_to(root))
        out[key] = "<dir>" if path.is_dir() else path.read_bytes()
    return out


def refused(capsys, argv: list[str], *words: str) -> str:
    """Run the CLI: exit 2, one line on stderr naming ``words``, no traceback."""
    assert main(argv) == 2
    err = capsys.readouterr().err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("bagbot: error: "), err
    for word in words:
        assert word in lines[0], (word, lines[0])
    return lines[0]


@pytest.fixture
def stopped(tmp_path, quick_config) -> Path:
    """A run stopped after 6 of its 16 records."""
    run_dir = tmp_path / "run"
    training.train(quick_config, run_dir, max_records=6)
    return run_dir


def edit_checkpoint(run_dir: Path, change) -> None:
    """Apply ``change`` to the parsed checkpoint and write it back (a hand edit)."""
    path = run_dir / CHECKPOINT_NAME
    doc = json.loads(path.read_text())
    change(doc)
    path.write_text(json.dumps(doc))


def _set(*keys_and_value):
    *keys, value = keys_and_value

    def change(doc):
        target = doc
        for key in keys[:-1]:
            target = target[key]
        target[keys[-1]] = value(target[keys[-1]]) if callable(value) else value

    return change


CHECKPOINT_EDITS = {
    "log_offset negative": (_set("log_offset", -1), "log_offset"),
    "log_offset a string": (_set("log_offset", "12"), "log_offset"),
    "log_offset mid-record": (_set("log_offset", lambda v: v - 5), "inside a line"),
    "log_offset past the end": (_set("log_offset", lambda v: v + 10_000), "shorter"),
    "log_records off by one": (_set("log_records", lambda v: v - 1), "log_records"),
    "steps a string": (_set("position", "steps", "3"), "position.steps"),
    "done_in_stage negative": (_set("position", "done_in_stage", -1), "done_in_stage"),
    "records negative": (_set("position", "records", -2), "position.records"),
    "in_episode a string": (_set("position", "in_episode", "no"), "in_episode"),
    "stage 999": (_set("position", "stage", 999), "position.stage"),
    "stage 4 after 6 steps": (_set("position", "stage", 4), "position.steps"),
    "position missing a key": (lambda d: d["position"].pop("records"), "missing"),
    "extra key": (_set("extra", 1), "extra"),
    "extra position key": (_set("position", "bonus", 1), "bonus"),
    "robot time NaN": (_set("totals", "robot_time_s", math.nan), "robot_time_s"),
    "failed count too high": (_set("totals", "failed", 99), "totals.failed"),
    "curve too short": (_set("curve", lambda v: v[:-1]), "curve"),
    "other learner": (_set("learner_name", "q-learning"), "learner_name"),
    "learner not an object": (_set("learner", [1, 2]), "learner"),
    "extra learner key": (_set("learner", "bogus", 1), "bogus"),
    "world frame_count negative": (_set("world", "frame_count", -3), "frame_count"),
    "world frame_count a string": (_set("world", "frame_count", "3"), "frame_count"),
    "extra world key": (_set("world", "bogus", 1), "bogus"),
    "a foreign kind": (_set("kind", "something"), "not a bagbot checkpoint"),
    "log digest not hex": (_set("log_sha256", "xyz"), "log_sha256"),
    "log digest of other bytes": (_set("log_sha256", "0" * 64), "SHA-256 differs"),
}


@pytest.mark.parametrize("case", sorted(CHECKPOINT_EDITS))
def test_hand_edited_checkpoint_is_refused(capsys, stopped, case):
    """Each hand edit of the checkpoint: one line naming the field, nothing changed."""
    change, word = CHECKPOINT_EDITS[case]
    edit_checkpoint(stopped, change)
    before = snapshot(stopped)
    refused(capsys, ["train", "--resume", str(stopped)], word)
    assert snapshot(stopped) == before


def _grow_line(run_dir: Path) -> None:
    path = run_dir / LOG_NAME
    lines = path.read_bytes().splitlines(keepends=True)
    lines[2] = lines[2].replace(
        b'"kind":"train"', b'"kind":"train","note":"edited by hand"'
    )
    path.write_bytes(b"".join(lines))


def _shrink_line(run_dir: Path) -> None:
    path = run_dir / LOG_NAME
    lines = path.read_bytes().splitlines(keepends=True)
    lines[1] = lines[1].replace(b'"kind":"train",', b"")
    path.write_bytes(b"".join(lines))


def _same_length_edit(run_dir: Path) -> None:
    path = run_dir / LOG_NAME
    data = bytearray(path.read_bytes())
    at = data.index(b'"setup_tries":1') + len(b'"setup_tries":')
    data[at : at + 1] = b"2"  # one digit: every length and line boundary the same
    path.write_bytes(bytes(data))


def _two_unsaved(run_dir: Path) -> None:
    lines = (run_dir / LOG_NAME).read_bytes().splitlines(keepends=True)
    with open(run_dir / LOG_NAME, "ab") as fh:
        fh.write(lines[0] + lines[1])


def _line_renumbered(run_dir: Path) -> None:
    path = run_dir / LOG_NAME
    lines = path.read_bytes().splitlines(keepends=True)
    lines[3] = lines[3].replace(b'"record":3', b'"record":7')
    path.write_bytes(b"".join(lines))


def _not_json(run_dir: Path) -> None:
    (run_dir / CHECKPOINT_NAME).write_bytes(b"\xff{not json")


def _checkpoint_dir(run_dir: Path) -> None:
    (run_dir / CHECKPOINT_NAME).unlink()
    (run_dir / CHECKPOINT_NAME).mkdir()


def _log_dir(run_dir: Path) -> None:
    (run_dir / LOG_NAME).unlink()
    (run_dir / LOG_NAME).mkdir()


def _config_latin1(run_dir: Path) -> None:
    (run_dir / "config.toml").write_bytes("# caf\xe9\n".encode("latin-1"))


def _config_not_toml(run_dir: Path) -> None:
    (run_dir / "config.toml").write_text("world = \n[train\n")


def _config_dir(run_dir: Path) -> None:
    (run_dir / "config.toml").unlink()
    (run_dir / "config.toml").mkdir()


def _meta_binary(run_dir: Path) -> None:
    (run_dir / "meta.json").write_bytes(b"\x80\x81")


def _lock_dir(run_dir: Path) -> None:
    (run_dir / "lock").unlink()
    (run_dir / "lock").mkdir()


def _empty_checkpoint(run_dir: Path) -> None:
    (run_dir / CHECKPOINT_NAME).write_bytes(b"")


def _log_line_not_object(run_dir: Path) -> None:
    path = run_dir / LOG_NAME
    lines = path.read_bytes().splitlines(keepends=True)
    lines[0] = (
        b"[" + b" " * (len(lines[0]) - 3) + b"]\n"
    )  # same length: the offset holds
    path.write_bytes(b"".join(lines))


DAMAGE = {
    "lock a directory": (_lock_dir, "lock file"),
    "checkpoint empty": (_empty_checkpoint, "JSON"),
    "log line not an object": (_log_line_not_object, "not a JSON object"),
    "log line grown": (_grow_line, "inside a line"),
    "log line shrunk": (_shrink_line, LOG_NAME),
    "log digit edited in place": (_same_length_edit, "SHA-256 differs"),
    "two records after the checkpoint": (_two_unsaved, "at most one unsaved record"),
    "log line renumbered": (_line_renumbered, "not record 3"),
    "checkpoint not JSON": (_not_json, "JSON"),
    "checkpoint a directory": (_checkpoint_dir, CHECKPOINT_NAME),
    "steps.jsonl a directory": (_log_dir, "is a directory"),
    "config.toml not UTF-8": (_config_latin1, "not UTF-8"),
    "config.toml not TOML": (_config_not_toml, "not valid TOML"),
    "config.toml a directory": (_config_dir, "config.toml"),
    "meta.json not UTF-8": (_meta_binary, "meta.json"),
}


@pytest.mark.parametrize("case", sorted(DAMAGE))
def test_damaged_run_dir_is_refused(capsys, stopped, case):
    """A damaged log, checkpoint, config or meta file: one line naming it, nothing changed."""
    damage, word = DAMAGE[case]
    damage(stopped)
    before = snapshot(stopped)
    refused(capsys, ["train", "--resume", str(stopped)], word)
    assert snapshot(stopped) == before


def test_run_dir_that_is_a_file_or_under_a_file(capsys, tmp_path):
    """A run directory that is a file, or whose parent is one: one line each, the file kept."""
    afile = tmp_path / "afile"
    afile.write_text("mine")
    refused(capsys, ["train", *QUICK, "--run-dir", str(afile)], "is a file")
    refused(capsys, ["train", *QUICK, "--run-dir", str(afile / "run")], "parent")
    refused(capsys, ["train", "--resume", str(afile)], "is a file")
    refused(capsys, ["evaluate", str(afile)], "is a file")
    assert afile.read_text() == "mine"


def test_read_only_run_dir_is_refused_before_anything_is_appended(capsys, stopped):
    """A read-only run directory: refused with one line; the log keeps its 6 records."""
    before = snapshot(stopped)
    with read_only(stopped):
        refused(capsys, ["train", "--resume", str(stopped)], "cannot be written")
    assert snapshot(stopped) == before


def test_unwritable_places_for_a_fresh_run(capsys, tmp_path):
    """A fresh run in a read-only directory, or under one: one line, nothing made."""
    empty = tmp_path / "empty"
    empty.mkdir()
    with read_only(empty):
        refused(capsys, ["train", *QUICK, "--run-dir", str(empty)], "cannot be written")
        refused(
            capsys,
            ["train", *QUICK, "--run-dir", str(empty / "run")],
            "cannot be created",
        )
    assert list(empty.iterdir()) == []


def test_empty_paths_are_refused(capsys):
    """--resume '', --run-dir '' and evaluate '' name the flag instead of starting a run."""
    refused(capsys, ["train", "--resume", ""], "--resume", "empty")
    refused(capsys, ["train", *QUICK, "--run-dir", ""], "--run-dir", "empty")
    refused(capsys, ["evaluate", ""], "RUN_DIR", "empty")


@pytest.mark.parametrize(
    "flags",
    [
        ["--seed", "3"],
        ["--learner", "q-learning"],
        ["--config", "run.toml"],
        ["--steps-per-state", "9"],
        ["--seed", "3", "--bag", "bag2"],
        ["--insecure", "--tunnel", "me@robot-pc"],
        ["--learner-param", "epsilon=0.5"],
    ],
)
def test_resume_refuses_flags_that_change_the_run(capsys, stopped, flags):
    """--resume RUN with a flag that would change the run: refused by the flag's name."""
    before = snapshot(stopped)
    named = [f for f in flags if f.startswith("--")]
    refused(capsys, ["train", "--resume", str(stopped), *flags], *named)
    assert snapshot(stopped) == before


def test_fresh_start_into_a_run_points_to_resume(capsys, stopped):
    """A fresh start into a run's directory says how to continue it; nothing changed."""
    before = snapshot(stopped)
    refused(
        capsys, ["train", *QUICK, "--run-dir", str(stopped)], "not empty", "--resume"
    )
    assert snapshot(stopped) == before


def test_fresh_start_into_a_run_in_use_names_its_holder(capsys, stopped):
    """A fresh start into a run another process trains now: 'in use by pid', not 'use --resume'."""
    from bagbot.run_lock import RunLock

    lock = RunLock(stopped, "train").acquire()  # the other start that won
    try:
        line = refused(
            capsys, ["train", *QUICK, "--run-dir", str(stopped)], f"pid {os.getpid()}"
        )
    finally:
        lock.release()
    assert "--resume" not in line and "use another --run-dir" in line


def test_not_a_run_gets_no_lock_file(capsys, tmp_path):
    """--resume on a directory that holds no run: refused, and no lock file is left in it."""
    other = tmp_path / "other"
    other.mkdir()
    (other / "notes.txt").write_text("mine")
    refused(capsys, ["train", "--resume", str(other)], "meta.json")
    assert sorted(p.name for p in other.iterdir()) == ["notes.txt"]


@pytest.mark.parametrize(
    ("old", "new", "named"),
    [
        (
            "timestep_s = 0.002",
            "timestep_s = 0.003",
            "physics.timestep_s 0.002 -> 0.003",
        ),
        (
            "max_failed_in_a_row = 3",
            "max_failed_in_a_row = 7",
            "train.max_failed_in_a_row 3 -> 7",
        ),
    ],
)
def test_a_hand_edited_run_config_is_refused_by_name(capsys, stopped, old, new, named):
    """config.toml changed after the run started: resume and evaluate name each key; nothing changes."""
    path = stopped / "config.toml"
    text = path.read_text()
    assert old in text
    path.write_text(text.replace(old, new))
    before = snapshot(stopped)
    for argv in (["train", "--resume", str(stopped)], ["evaluate", str(stopped)]):
        refused(capsys, argv, "changed since the run started", named)
    assert snapshot(stopped) == before


def test_a_new_robot_address_in_the_run_config_is_taken_and_logged(
    capsys, caplog, stopped
):
    """Only the link keys edited (real.host, real.port): the resume goes on and a warning names them."""
    path = stopped / "config.toml"
    text = path.read_text()
    path.write_text(
        text.replace('host = ""', 'host = "robot-pc.local"').replace(
            "port = 0", "port = 9091"
        )
    )
    with caplog.at_level("WARNING", logger="bagbot.run_dir"):
        assert main(["train", "--resume", str(stopped)]) == 0
    warned = [r.getMessage() for r in caplog.records if r.name == "bagbot.run_dir"]
    assert len(warned) == 1, warned  # once, though the resume reads the config again
    assert "robot's address changed" in warned[0]
    assert 'real.host "" -> "robot-pc.local"' in warned[0]
    assert "real.port 0 -> 9091" in warned[0]


@pytest.mark.parametrize(
    ("old", "new", "named"),
    [
        ("insecure = false", "insecure = true", "real.insecure false -> true"),
        ('bag = ""', 'bag = "bag2"', 'real.bag "" -> "bag2"'),
    ],
)
def test_a_link_edit_beside_another_key_is_refused(capsys, stopped, old, new, named):
    """real.host edited with a key that is not where the robot is reached (insecure too): refused, both named."""
    path = stopped / "config.toml"
    text = path.read_text().replace('host = ""', 'host = "robot-pc.local"')
    path.write_text(text.replace(old, new))
    line = refused(
        capsys,
        ["train", "--resume", str(stopped)],
        "changed since the run started",
        named,
    )
    assert "real.host" in line


def test_a_comment_added_to_the_run_config_is_taken(capsys, stopped):
    """Only the values count: a comment in config.toml resumes as before."""
    path = stopped / "config.toml"
    path.write_text("# a note of the operator\n" + path.read_text())
    assert main(["train", "--resume", str(stopped)]) == 0


def test_a_changed_config_whose_meta_lost_its_table_is_refused(capsys, stopped):
    """meta.json with the config's SHA-256 but no table: an edited config is still refused."""
    meta = json.loads((stopped / "meta.json").read_text())
    del meta["config"]
    (stopped / "meta.json").write_text(json.dumps(meta))
    path = stopped / "config.toml"
    path.write_text(
        path.read_text().replace("max_failed_in_a_row = 3", "max_failed_in_a_row = 7")
    )
    refused(
        capsys, ["train", "--resume", str(stopped)], "changed since the run started"
    )


def test_a_run_from_before_meta_kept_its_config_keeps_it_from_its_resume(
    capsys, stopped
):
    """An older run's meta.json gains the config at its resume; an edit after it is refused."""
    meta = json.loads((stopped / "meta.json").read_text())
    del meta["config_sha256"], meta["config"]
    (stopped / "meta.json").write_text(json.dumps(meta))
    assert main(["train", "--resume", str(stopped), "--max-records", "1"]) == 0
    assert "config_sha256" in json.loads((stopped / "meta.json").read_text())
    capsys.readouterr()
    path = stopped / "config.toml"
    path.write_text(
        path.read_text().replace("max_failed_in_a_row = 3", "max_failed_in_a_row = 7")
    )
    refused(
        capsys, ["train", "--resume", str(stopped)], "train.max_failed_in_a_row 3 -> 7"
    )


@pytest.mark.parametrize("version", [True, 1.0, "1"])
@pytest.mark.parametrize("where", ["meta.json", "checkpoint.json"])
def test_a_format_version_that_only_equals_1_is_refused(
    capsys, stopped, where, version
):
    """format_version true, 1.0 or "1" in meta.json or the checkpoint: refused (only the integer 1 is the format)."""
    path = stopped / where
    doc = json.loads(path.read_text())
    doc["format_version"] = version
    path.write_text(json.dumps(doc))
    refused(capsys, ["train", "--resume", str(stopped)], where)


@pytest.mark.parametrize("version", ["true", "1.0"])
def test_a_run_config_whose_format_version_only_equals_1_is_refused(tmp_path, version):
    """format_version = true or 1.0 in a run config is a ConfigError naming the key."""
    from bagbot.config import RunConfig
    from plugins.errors import ConfigError

    path = tmp_path / "run.toml"
    path.write_text(f"format_version = {version}\n")
    with pytest.raises(ConfigError, match="format_version"):
        RunConfig.load(path)
