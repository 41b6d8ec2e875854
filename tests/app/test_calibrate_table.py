"""``bagbot calibrate --table``: a rendered table of known height and tilt through the files camera."""

from __future__ import annotations

import re
import tomllib

import numpy as np
import pytest

from bagbot.cell_config import load_real_config
from bagbot.cli.main import main
from perception import synthetic
from perception.cameras.files import save_frame
from perception.geometry import default_camera
from perception.render import render_scene
from perception.table_plane import camera_over_table

CAM = default_camera()

CELL = f"""# the operator's notes stay
[cell]
speed_scale = 0.3  # slow on the first day
table_z_m = 0.0

[camera]
T_base_camera = {CAM.T_base_camera.tolist()}

[driver]
connect_timeout_s = 1.0
"""


def render_table(directory, height_m, tilt_deg=0.0, depth=True):
    """A noisy frame of an opened bag on a table at ``height_m``; the files camera's options."""
    scene = synthetic.opened_scene(center=(0.0, 0.0))
    scene.cube_center_m = (0.0, 0.3)
    frame = render_scene(
        scene,
        camera_over_table(CAM, height_m, tilt_deg, 60.0),
        noise_std_m=0.002,
        rng=np.random.default_rng(7),
    )
    paths = save_frame(frame, directory, "table")
    options = ["--camera", "files", "--camera-option", f"color={paths['color']}"]
    if depth:
        options += ["--camera-option", f"depth={paths['depth']}"]
    return options


@pytest.fixture
def cell(tmp_path):
    path = tmp_path / "cell.toml"
    path.write_text(CELL)
    return path


def calibrate(cell, camera_options, *extra):
    return main(
        ["calibrate", "--table", *camera_options, "--cell-config", str(cell), *extra]
    )


def test_writes_the_measured_height_and_keeps_the_file(tmp_path, cell, capsys):
    """A table 7 mm low, tilted 0.2 deg: table_z_m within 1 mm; comments, keys, tables kept."""
    options = render_table(tmp_path, -0.007, 0.2)
    assert calibrate(cell, options) == 0
    out = capsys.readouterr().out
    written = cell.read_text()
    cfg = load_real_config(cell)
    assert abs(cfg.cell.table_z_m - (-0.007)) < 0.001
    assert (
        "# the operator's notes stay" in written
        and "# slow on the first day" in written
    )
    data = tomllib.loads(written)
    assert data["cell"]["speed_scale"] == 0.3 and data["driver"] == {
        "connect_timeout_s": 1.0
    }
    assert (
        cfg.calibrated and "workspace_min_m" not in data["cell"]
    )  # the floor is above
    first = out.splitlines()[0]
    assert first.startswith("table plane: z = -0.007") and "tilt 0.2" in first
    inliers = float(re.search(r"inliers ([0-9.]+)%", first).group(1))
    assert inliers > 95.0  # 2 mm noise well inside the 13 mm inlier threshold
    rms_mm = float(re.search(r"rms residual ([0-9.]+) mm", first).group(1))
    assert 1.5 < rms_mm < 2.5  # the rendered 2 mm noise (and 1 mm PNG steps)
    assert "wrote [cell] table_z_m" in out


def test_a_cell_without_a_cell_table_gets_one(tmp_path, capsys):
    """Only [camera] in the file: a [cell] table is added with table_z_m."""
    path = tmp_path / "cell.toml"
    path.write_text(f"[camera]\nT_base_camera = {CAM.T_base_camera.tolist()}\n")
    assert calibrate(path, render_table(tmp_path, -0.004)) == 0
    assert abs(load_real_config(path).cell.table_z_m + 0.004) < 0.001


def test_a_table_above_the_workspace_floor_raises_the_floor(tmp_path, cell, capsys):
    """Measured 12 mm up: workspace_min_m z becomes the table height (the box only shrinks)."""
    assert calibrate(cell, render_table(tmp_path, 0.012)) == 0
    out = capsys.readouterr().out
    cfg = load_real_config(cell)
    assert abs(cfg.cell.table_z_m - 0.012) < 0.001
    assert cfg.cell.workspace_min_m == (0.25, -0.45, cfg.cell.table_z_m)
    assert "workspace_min_m z raised from 0.0000" in out


def test_a_table_that_leaves_the_cells_home_unsafe_is_refused(tmp_path, cell, capsys):
    """A home 7.7 mm clear of a table at 0 and a table measured 12 mm up: refused naming home_q_rad, the file unchanged."""
    home = [0.0, 0.77, 0.0, -1.5708, 0.0, 0.785398, 0.0]  # tool down, TCP 5.5 cm up
    cell.write_text(CELL.replace("[cell]\n", f"[cell]\nhome_q_rad = {home}\n", 1))
    before = cell.read_text()
    assert load_real_config(cell).cell.home_q_rad == tuple(home)  # clear at z = 0
    code = calibrate(cell, render_table(tmp_path, 0.012))
    err = capsys.readouterr().err
    assert code == 2 and "home_q_rad" in err and "table_margin_m" in err
    assert cell.read_text() == before


def test_a_tilt_above_tolerance_is_reported(tmp_path, cell, capsys):
    """A 1.5 deg tilt is written but flagged: a real run will refuse to start."""
    assert calibrate(cell, render_table(tmp_path, -0.003, 1.5)) == 0
    out = capsys.readouterr().out
    assert "warning: the tilt 1.5" in out and "will refuse to start" in out


def test_uncalibrated_camera_is_refused(tmp_path, capsys):
    """No [camera] T_base_camera: one line naming it, exit 2, the file untouched."""
    path = tmp_path / "cell.toml"
    path.write_text("[cell]\nspeed_scale = 0.3\n")
    assert calibrate(path, render_table(tmp_path, 0.0)) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "T_base_camera" in err[0]
    assert path.read_text() == "[cell]\nspeed_scale = 0.3\n"


def test_colour_only_frames_are_refused(tmp_path, cell, capsys):
    """A camera without depth: one line saying so, exit 2, the file untouched."""
    assert calibrate(cell, render_table(tmp_path, 0.0, depth=False)) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "no depth" in err[0]
    assert cell.read_text() == CELL


@pytest.mark.parametrize(
    ("content", "expected"),
    [(b"\xff\xfe[cell]\n", "not UTF-8"), (b"[cell\n", "not valid TOML")],
)
def test_broken_cell_files_are_refused(tmp_path, content, expected, capsys):
    """A non-UTF-8 or non-TOML cell file: one line naming the file, exit 2, unchanged."""
    path = tmp_path / "cell.toml"
    path.write_bytes(content)
    assert calibrate(path, render_table(tmp_path, 0.0)) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and str(path) in err[0] and expected in err[0]
    assert path.read_bytes() == content


def test_missing_cell_file_is_refused(tmp_path, capsys):
    """--cell-config naming no file: one line, exit 2, nothing created."""
    path = tmp_path / "none.toml"
    assert calibrate(path, render_table(tmp_path, 0.0)) == 2
    assert "file not found" in capsys.readouterr().err
    assert not path.exists()


@pytest.mark.parametrize(
    ("extra", "name"),
    [
        (["--frames", "0"], "--frames"),
        (["--dir", "x"], "--table"),
        (["--out", "p.toml"], "--out"),
        (["--overlay", "m.png"], "--overlay"),
    ],
)
def test_flags_that_cannot_apply_are_refused(tmp_path, cell, extra, name, capsys):
    """--frames 0, --table with --dir, --out/--overlay without --colours: one line naming the flag, exit 2."""
    assert calibrate(cell, render_table(tmp_path, 0.0), *extra) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and name in err[0]
    assert cell.read_text() == CELL


def test_hand_eye_mode_still_needs_a_directory(cell, capsys):
    """Without --table, a missing --dir is named: one line, exit 2."""
    assert main(["calibrate", "--cell-config", str(cell)]) == 2
    assert "--dir" in capsys.readouterr().err
