"""The bad-input contract, case by case, through the CLI in-process.

For every case of the table (tests/app/bad_input_*.py): exit code 2, exactly
one line on stderr besides argparse's usage lines, naming the input; no
traceback anywhere; no file in the case folder or the shared materials
created, changed or deleted. Slow pass: the same table as real processes
(tests/app/test_bad_inputs_process.py).
"""

from __future__ import annotations

import hashlib
import shutil
import socket
import sys
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).parent))

from bad_input_cases import FILE_KINDS, Case, numeric_cases, sample_cases
from bad_input_dry_run import dry_run_cases
from bad_input_flags import evaluate_cases, flag_cases, plugin_cases, table_cases
from bad_input_more import file_cases, image_cases, output_cases
from bad_input_review import review_cases
from bad_input_view import view_cases

from bagbot.cli.main import main

CASES: list[Case] = [
    *numeric_cases(FILE_KINDS),
    *sample_cases(),
    *file_cases(),
    *image_cases(),
    *output_cases(),
    *flag_cases(),
    *table_cases(),
    *evaluate_cases(),
    *plugin_cases(),
    *dry_run_cases(),
    *view_cases(),
    *review_cases(),
]


def make_materials(folder: Path) -> Path:
    """A rendered s1 frame (colour PNG, depth PNG in mm, intrinsics JSON) and a trained run."""
    from perception import synthetic
    from perception.cameras.files import save_frame
    from perception.geometry import default_camera
    from perception.render import render_scene

    frame = render_scene(
        synthetic.expanded_scene(yaw_rad=0.2),
        default_camera(),
        0.001,
        np.random.default_rng(0),
    )
    save_frame(frame, folder, "s1")
    # A trained run for evaluate's cases (seconds: ground truth, no planning).
    quick = ["--observer", "oracle", "--planning", "skip", "--steps-per-state", "1"]
    assert main(["train", "--run-dir", str(folder / "run"), *quick]) == 0
    return folder


@pytest.fixture(scope="module")
def materials(tmp_path_factory) -> Path:
    """The shared materials of the cases (see :func:`make_materials`)."""
    return make_materials(tmp_path_factory.mktemp("materials"))


@pytest.fixture(scope="module")
def closed_port() -> int:
    """A loopback port nothing listens on."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _fill(text: str, materials: Path, port: int) -> str:
    return text.replace("{m}", str(materials)).replace("{port}", str(port))


#: A calibrated cell config (the default overhead camera), in every case folder.
CALIBRATED = (
    "[camera]\nT_base_camera = [[0.0, -1.0, 0.0, 0.55], [-1.0, 0.0, 0.0, 0.0], "
    "[0.0, 0.0, -1.0, 1.17], [0.0, 0.0, 0.0, 1.0]]\n"
)


def _write(folder: Path, case: Case, materials: Path, port: int) -> None:
    (folder / "calib.toml").write_text(CALIBRATED, encoding="utf-8")
    for rel, content in case.files.items():
        path = folder / rel
        path.parent.mkdir(parents=True, exist_ok=True)
        if content == "@dir":
            path.mkdir(exist_ok=True)
        elif isinstance(content, str) and content.startswith("@copy:"):
            shutil.copy(_fill(content[6:], materials, port), path)
        elif isinstance(content, bytes):
            path.write_bytes(content)
        else:
            path.write_text(_fill(content, materials, port), encoding="utf-8")


def snapshot(*folders: Path) -> dict[str, str]:
    """Every file and folder under ``folders`` with a hash of its bytes."""
    out: dict[str, str] = {}
    for folder in folders:
        for path in sorted(folder.rglob("*")):
            digest = (
                "dir" if path.is_dir() else hashlib.sha1(path.read_bytes()).hexdigest()
            )
            out[str(path)] = digest
    return out


def is_usage(line: str) -> bool:
    """Argparse's usage block: ``usage: ...`` and its indented continuation lines."""
    return line.startswith("usage:") or line.startswith(" ")


def contract_problems(
    case: Case, code: object, out: str, err: str, changed: bool
) -> list[str]:
    """What the outcome breaks of the contract (empty: it holds)."""
    problems = []
    if code != 2:
        problems.append(f"exit code {code!r}, expected 2")
    if "Traceback" in out + err:
        problems.append("a traceback")
    lines = [line for line in err.splitlines() if line.strip() and not is_usage(line)]
    if len(lines) != 1:
        problems.append(f"{len(lines)} lines on stderr, expected 1: {lines[:4]}")
    elif not all(any(n in lines[0] for n in name.split("|")) for name in case.names):
        problems.append(f"the line does not name {case.names}: {lines[0]!r}")
    if out.strip():
        problems.append(f"stdout not empty: {out[:200]!r}")
    if changed:
        problems.append("files were created, changed or deleted")
    return problems


@pytest.fixture
def plugin_learners(monkeypatch) -> Iterator[None]:
    """Plugin learners whose factories refuse keywords (registered through the hook)."""
    import bagbot.registry
    from plugins.hookspecs import hookimpl
    from plugins.manager import load_plugins

    def strict(seed: int | None = None, temperature: float = 0.1) -> object:
        raise AssertionError("never built in these cases")

    def kwargs(**options: object) -> object:
        raise TypeError(
            f"kwargs() got an unexpected keyword argument {next(iter(options))!r}"
        )

    def number(seed: int | None = None) -> object:
        return 42

    def seedless(temperature: float = 0.1) -> object:
        raise AssertionError("never built in these cases")

    class Plugin:
        @hookimpl
        def register_learners(self, register):
            register("strict-plugin", strict, description="takes seed, temperature")
            register("kwargs-plugin", kwargs, description="raises TypeError itself")
            register("seedless-plugin", seedless, description="takes no seed")
            register("number-plugin", number, description="makes 42, no learner")

    plugins = load_plugins(
        bagbot.registry.BUILTIN_PLUGINS,
        autoload=False,
        extra=[("test-plugin", Plugin())],
    )
    monkeypatch.setattr(bagbot.registry, "default_plugins", lambda: plugins)
    yield


@pytest.mark.parametrize("case", CASES, ids=[c.id for c in CASES])
def test_bad_input(
    case, materials, closed_port, tmp_path, monkeypatch, capsys, request
):
    """The case exits 2 with one line naming the input, no traceback, nothing written."""
    if case.plugin:
        request.getfixturevalue("plugin_learners")
    _write(tmp_path, case, materials, closed_port)
    monkeypatch.chdir(tmp_path)
    before = snapshot(tmp_path, materials)
    argv = [_fill(a, materials, closed_port) for a in case.argv]
    try:
        code: object = main(argv)
    except SystemExit as exc:  # argparse
        code = exc.code
    except BaseException as exc:
        import traceback

        code = f"raised {type(exc).__name__}"
        print("".join(traceback.format_exception(exc)), file=sys.stderr)
    captured = capsys.readouterr()
    changed = snapshot(tmp_path, materials) != before
    problems = contract_problems(case, code, captured.out, captured.err, changed)
    assert not problems, f"{case.id} argv={argv}: " + "; ".join(problems)


def test_the_table_is_large_and_distinct():
    """More than 264 distinct cases, over every command and several classes."""
    ids = [c.id for c in CASES]
    assert len(ids) == len(set(ids))
    assert len(CASES) > 264
    commands = {c.argv[0] for c in CASES}
    assert commands >= {
        "train",
        "demo",
        "experiment",
        "perceive",
        "dry-run",
        "execute",
        "calibrate",
    }
