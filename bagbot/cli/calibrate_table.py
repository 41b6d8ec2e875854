"""``bagbot calibrate --table``: measure the table plane and write ``[cell] table_z_m``.

Needs a cell config whose camera is calibrated (``[camera] T_base_camera``,
from the hand-eye calibration). Reads ``--frames`` depth frames from the
camera source (the bag and the object may lie on the table: their pixels are
left out), fits the plane by RANSAC in the base frame
(:mod:`perception.table_plane`), and writes its height at the centre of the
workspace box to ``[cell] table_z_m``, editing the file in place with tomlkit
so every other table, key and comment is kept. A workspace box whose floor
lies below the measured table is raised to it (the box only shrinks). Prints
the height, the tilt, the inlier fraction and the RMS residual.
"""

from __future__ import annotations

import argparse
import os
import tempfile
from pathlib import Path
from typing import Any

import tomlkit
from tomlkit.exceptions import TOMLKitError

from bagbot.cell_config import load_real_config
from bagbot.cli.checks import camera_options, check_output_file
from bagbot.table_check import TableCheck, workspace_centre_xy
from motion.cell import Cell
from perception.table_plane import TableFitSettings, TablePlane, measure_table
from plugins.errors import ConfigError, InvalidValueError


def add_table_options(parser: argparse.ArgumentParser) -> None:
    """The ``--table`` mode's flags (camera flags are shared with the hand-eye mode)."""
    parser.add_argument(
        "--table",
        action="store_true",
        help="measure the table plane with the calibrated camera and write [cell] table_z_m",
    )
    parser.add_argument(
        "--frames",
        type=int,
        default=3,
        metavar="N",
        help="--table: depth frames whose table points are pooled (default 3)",
    )


def _read_cell_text(path: Path) -> str:
    """The cell config's text; a missing, unreadable or non-UTF-8 file is a ConfigError."""
    try:
        return path.read_bytes().decode("utf-8")
    except FileNotFoundError:
        raise ConfigError(
            str(path), "file not found (run the hand-eye calibration first)"
        ) from None
    except OSError as exc:
        raise ConfigError(str(path), f"cannot read: {exc.strerror or exc}") from None
    except UnicodeDecodeError as exc:
        raise ConfigError(str(path), f"not UTF-8 text ({exc.reason})") from None


def read_frames(args: argparse.Namespace) -> list[Any]:
    """``args.frames`` frames from the camera source."""
    from bagbot.registry import default_plugins

    if isinstance(args.frames, bool) or not 1 <= args.frames <= 100:
        raise InvalidValueError("--frames", args.frames, "an integer in 1 .. 100")
    camera = default_plugins().cameras.create(
        args.camera, **camera_options(args.camera_option)
    )
    camera.start()
    try:
        return [camera.read() for _ in range(args.frames)]
    finally:
        camera.stop()


def new_cell_values(cell: Cell, z_m: float) -> dict[str, Any]:
    """The [cell] keys to write: table_z_m, and a workspace floor raised to it if below."""
    values: dict[str, Any] = {"table_z_m": z_m}
    lo = cell.workspace_min_m
    if lo[2] < z_m:
        values["workspace_min_m"] = [lo[0], lo[1], z_m]
    new = cell.with_overrides(
        **{k: tuple(v) if isinstance(v, list) else v for k, v in values.items()}
    )  # validated like any cell before anything is written
    if new.home_q_rad is not None:  # the cell's home must stay clear of the new table
        from motion.model import RobotModel

        RobotModel.load(new)
    return values


def write_cell_values(path: Path, text: str, values: dict[str, Any]) -> None:
    """Set the keys under [cell] of the TOML ``text``, keep the rest, replace ``path`` atomically."""
    try:
        doc = tomlkit.parse(text)
    except TOMLKitError as exc:
        raise ConfigError(str(path), f"not valid TOML: {exc}") from None
    if "cell" not in doc:
        doc.add("cell", tomlkit.table())
    table = doc["cell"]
    for key, value in values.items():
        table[key] = value
    try:
        fd, tmp = tempfile.mkstemp(
            dir=path.parent, prefix=f".{path.name}.", suffix=".tmp"
        )
    except OSError as exc:
        raise ConfigError(str(path), f"cannot write: {exc.strerror or exc}") from None
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as out:
            out.write(tomlkit.dumps(doc))
        os.replace(tmp, path)
    except OSError as exc:
        Path(tmp).unlink(missing_ok=True)
        raise ConfigError(str(path), f"cannot write: {exc.strerror or exc}") from None


def report_lines(
    plane: TablePlane, check: TableCheck, values: dict[str, Any]
) -> list[str]:
    """What the operator reads: the plane's figures and what changed."""
    x, y = check.centre_xy_m
    z = float(values["table_z_m"])
    lines = [
        f"table plane: z = {z:.4f} m at the workspace centre ({x:.3f}, {y:.3f}) m; "
        f"tilt {plane.tilt_deg:.2f} deg; inliers {plane.inlier_fraction:.1%} of "
        f"{plane.n_points} points; rms residual {plane.rms_residual_m * 1000:.2f} mm",
        f"table_z_m: {check.cell.table_z_m:.4f} -> {z:.4f} m "
        f"({(z - check.cell.table_z_m) * 1000:+.1f} mm)",
    ]
    if "workspace_min_m" in values:
        lines.append(
            f"workspace_min_m z raised from {check.cell.workspace_min_m[2]:.4f} to "
            f"{z:.4f} m (nothing below the table)"
        )
    if plane.tilt_deg > check.cell.table_tilt_tolerance_deg:
        lines.append(
            f"warning: the tilt {plane.tilt_deg:.2f} deg is above table_tilt_tolerance_deg "
            f"{check.cell.table_tilt_tolerance_deg:g}: a real run will refuse to start; "
            "level the table or redo the hand-eye calibration"
        )
    return lines


def run_table(args: argparse.Namespace) -> int:
    """Measure the table, write ``[cell] table_z_m``, print the figures."""
    path = Path(args.cell_config)
    text = _read_cell_text(path)
    # its folder must take the atomic replace: checked before the camera starts
    check_output_file("--cell-config", args.cell_config)
    cfg = load_real_config(path)
    if not cfg.calibrated:
        raise ConfigError(
            str(path),
            "no [camera] T_base_camera: run the hand-eye calibration (bagbot calibrate --dir ...) first",
            "camera.T_base_camera",
        )
    plane = measure_table(read_frames(args), cfg.camera.model(), TableFitSettings())
    centre = workspace_centre_xy(cfg.cell)
    z = round(plane.height_at(*centre), 5)  # 0.01 mm: far below the depth noise
    values = new_cell_values(cfg.cell, z)
    write_cell_values(path, text, values)
    check = TableCheck(plane, cfg.cell, centre)
    for line in report_lines(plane, check, values):
        print(line)
    print(f"wrote [cell] table_z_m to {path}")
    return 0
