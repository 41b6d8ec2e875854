"""What the operator is told apart from the output: questions and an unfinished run on stderr, stdout (--json) the output alone."""

from __future__ import annotations

import io
import json
import sys

import pytest

from bagbot.cli.main import main
from bagbot.console import ask
from bagbot.real_world import console_confirm


def test_ask_prompts_on_stderr_and_reads_one_line(monkeypatch, capsys) -> None:
    """ask: the prompt on stderr, nothing on stdout, the line without its newline; EOFError at the end."""
    monkeypatch.setattr(sys, "stdin", io.StringIO("yes\r\n"))
    assert ask("go? ") == "yes"
    out, err = capsys.readouterr()
    assert out == "" and err == "go? "
    with pytest.raises(EOFError):
        ask("again? ")


def test_the_motion_question_is_asked_on_stderr(monkeypatch, capsys) -> None:
    """console_confirm: the plan's summary and question on stderr; only y/yes is a yes."""
    monkeypatch.setattr(sys, "stdin", io.StringIO("y\nn\n"))
    assert console_confirm("dry-run: grasp+lift, 5 segments\nMove the arm?")
    assert not console_confirm("Move the arm?")
    out, err = capsys.readouterr()
    assert out == "" and err.count("[y/N]") == 2 and "5 segments" in err


def test_train_json_with_the_human_gate_prints_one_json_document(
    tmp_path, monkeypatch, capsys
) -> None:
    """A run with --human-gate --json: stdout parses as JSON; the gate's questions are on stderr."""
    monkeypatch.setattr(sys, "stdin", io.StringIO("y\n" * 4))
    argv = ["train", "--steps-per-state", "1", "--human-gate", "--json"]
    assert main([*argv, "--run-dir", str(tmp_path / "run")]) == 0
    out, err = capsys.readouterr()
    summary = json.loads(out)
    assert summary["steps"] == 4
    assert err.count("valid step? [y/n]") == 4


def test_a_run_stopped_by_max_records_says_it_is_unfinished(tmp_path, capsys) -> None:
    """--max-records 2 of 8 steps: exit 0, one stderr line with the resume command, finished false."""
    run = tmp_path / "run"
    argv = ["train", "--steps-per-state", "2", "--max-records", "2", "--json"]
    assert main([*argv, "--run-dir", str(run)]) == 0
    out, err = capsys.readouterr()
    assert json.loads(out)["finished"] is False
    assert err.strip() == (
        f"bagbot: stopped after 2 records (--max-records; 2 in the run), the run "
        f"unfinished; continue with: bagbot train --resume {run}"
    )
    # a resume counts its own records, and says how many the run holds
    assert main(["train", "--resume", str(run), "--max-records", "3", "--json"]) == 0
    out, err = capsys.readouterr()
    assert json.loads(out)["records"] == 5
    assert "stopped after 3 records (--max-records; 5 in the run)" in err
    assert main(["train", "--resume", str(run), "--json"]) == 0
    out, err = capsys.readouterr()
    assert json.loads(out)["finished"] is True and "stopped after" not in err
