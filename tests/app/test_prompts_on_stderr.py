"""The operator's questions go to stderr, so a command's stdout (``--json``) stays its output alone."""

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
