"""`bagbot view RUN_DIR` draws the run's own cell (its config's cell config), not the default one."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from bagbot.cli.main import build_parser, main
from bagbot.run_dir import CONFIG_NAME, load_run_config, write_meta

pytest.importorskip("viser", reason="the [view] extra (viser) is not installed")

#: A cell unlike the default one: a raised table and a smaller workspace box.
CELL = """[cell]
table_z_m = 0.08
workspace_min_m = [0.30, -0.40, 0.08]
workspace_max_m = [0.80, 0.40, 0.70]
"""


@pytest.fixture(scope="module")
def trained(tmp_path_factory) -> Path:
    """A short sim run (ground truth, no planning) to re-dress as a real run."""
    run = tmp_path_factory.mktemp("cellrun") / "run"
    quick = ["--observer", "oracle", "--planning", "skip", "--steps-per-state", "1"]
    assert main(["train", "--run-dir", str(run), *quick]) == 0
    return run


def _as_real_run(trained: Path, folder: Path, cell_config: str) -> Path:
    """A copy of ``trained`` whose config says it ran on the real cell of ``cell_config``."""
    run = folder / "realrun"
    run.mkdir()
    for name in ("meta.json", "steps.jsonl"):
        (run / name).write_bytes((trained / name).read_bytes())
    text = (trained / CONFIG_NAME).read_text(encoding="utf-8")
    text = text.replace('world = "sim"', 'world = "real"')
    text = text.replace('cell_config = ""', f"cell_config = {cell_config!r}")
    (run / CONFIG_NAME).write_text(text, encoding="utf-8")
    write_meta(run)  # as if the run had started with that config
    # a relative path (a run made before they were kept absolute) reads from here
    expected = str(Path(cell_config).absolute()) if cell_config else ""
    assert load_run_config(run).real.cell_config == expected
    return run


def _page(run: Path, port: int) -> dict[str, object]:
    """The view's scene nodes for ``run`` built by the command's own preparation."""
    from bagbot.cli.view_cmd import prepare
    from bagbot.view.serve import open_view_server

    args = build_parser().parse_args(["view", str(run), "--port", str(port)])
    build = prepare(args)
    server = open_view_server(port)
    try:
        close = build(server)
        close()
        return dict(server.scene._handle_from_node_name)
    finally:
        server.stop()


@pytest.mark.parametrize("relative", [False, True], ids=["absolute", "relative"])
def test_view_draws_the_runs_cell(trained, tmp_path, monkeypatch, relative, free_port):
    """The table and workspace box are the run's cell config's (raised table), not the default."""
    (tmp_path / "cell.toml").write_text(CELL, encoding="utf-8")
    monkeypatch.chdir(tmp_path)
    path = "cell.toml" if relative else str(tmp_path / "cell.toml")
    nodes = _page(_as_real_run(trained, tmp_path, path), free_port())
    table_top = nodes["/cell/table"].position[2] + 0.0101
    assert table_top == pytest.approx(0.08, abs=1e-6)
    edges = np.asarray(nodes["/cell/workspace"].points).reshape(-1, 3)
    np.testing.assert_allclose(edges.min(axis=0), (0.30, -0.40, 0.08), atol=1e-6)
    np.testing.assert_allclose(edges.max(axis=0), (0.80, 0.40, 0.70), atol=1e-6)


def test_sim_run_draws_the_default_cell(trained, free_port):
    """A sim run planned on the default cell, and its page draws that one (table at z 0)."""
    from motion.cell import Cell

    nodes = _page(trained, free_port())
    assert nodes["/cell/table"].position[2] + 0.0101 == pytest.approx(
        Cell().table_z_m, abs=1e-6
    )


@pytest.mark.parametrize(
    "content", [None, "@dir", "not = = toml", "[cell]\ntable_z_m = nan\n"]
)
def test_broken_cell_of_a_run_is_one_line(
    trained, tmp_path, capsys, content, free_port
):
    """A run whose cell config is gone, a folder, not TOML or out of range: exit 2, one line."""
    cell = tmp_path / "cell.toml"
    if content == "@dir":
        cell.mkdir()
    elif content is not None:
        cell.write_text(content, encoding="utf-8")
    run = _as_real_run(trained, tmp_path, str(cell))
    code = main(["view", str(run), "--port", str(free_port())])
    err = capsys.readouterr().err.strip()
    assert code == 2 and len(err.splitlines()) == 1, err
    assert "real.cell_config" in err and str(cell) in err and "Traceback" not in err


def test_one_step_run_slider_end_shows_the_step(trained, tmp_path, free_port):
    """A run with one training step: the slider's top end (1) shows that step, no IndexError."""
    from bagbot.view.serve import open_view_server
    from bagbot.view.viewer import RunView, read_steps

    run = _as_real_run(trained, tmp_path, "")
    first = (run / "steps.jsonl").read_bytes().splitlines(keepends=True)[0]
    (run / "steps.jsonl").write_bytes(first)
    records = read_steps(run)
    server = open_view_server(free_port())
    try:
        page = RunView(server, _model(), _cell(), records)
        page.show(1)
        assert "record 0" in page.text.content
        page.close()
    finally:
        server.stop()


def _cell():
    from motion.cell import Cell

    return Cell()


def _model():
    from motion.model import RobotModel

    return RobotModel.load(_cell())
