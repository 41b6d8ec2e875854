"""``bagbot calibrate``: hand-eye calibration of the fixed camera (eye-to-hand, ChArUco on the flange).

Two ways to get samples:

- ``--collect POSES.toml --host HOST``: the arm visits each joint
  configuration of ``[[pose]] q_rad = [...]`` (each move planned as a straight
  joint move and passed through the plan check, confirmed unless ``--yes``),
  waits ``--settle`` seconds, grabs a frame and records the measured joints and
  the flange pose (forward kinematics). Images and ``samples.json`` go to
  ``--dir``.
- ``--dir DIR`` alone: solve from a directory written before (or by hand:
  ``samples.json`` lists ``{"image": "000.png", "T_base_gripper": 4x4}`` or
  ``{"image": ..., "q_rad": [7 joints]}``, plus ``"intrinsics"``).

Then the board is found in every image (poses where it is not are skipped and
reported), ``cv2.calibrateHandEye`` solves T_base_camera, the ``[camera]``
table of ``--cell-config`` is written (other tables kept) and the residual is
printed. Exit 2 on bad input (too few usable images, a broken file, ...).

``--table`` instead measures the table plane with the calibrated camera and
writes ``[cell] table_z_m`` (see ``bagbot/cli/calibrate_table.py``).
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from pathlib import Path
from typing import Any

import cv2
import numpy as np

from bagbot.cell_config import load_real_config
from bagbot.cli import calibrate_colours
from bagbot.cli.checks import (
    camera_options,
    check_output_dir,
    check_output_file,
    flag_number,
)
from bagbot.cli.run_options import add_link_options
from bagbot.real_settings import RealSettings
from bagbot.real_world import console_confirm, describe_plan
from perception.geometry import CameraIntrinsics
from perception.handeye import (
    METHODS,
    BoardNotFoundError,
    BoardSpec,
    HandEyeSample,
    best_of_methods,
    detect_board,
    dump_toml,
    solve_eye_to_hand,
    update_cell_config,
)
from plugins.checks import check_vector, read_document
from plugins.errors import ConfigError, FlagUsageError, InvalidValueError

SAMPLES_FILE = "samples.json"
#: Joint angles beyond a full turn are no joint angles of the iiwa (limits <= 3.06 rad).
MAX_JOINT_RAD = 2 * math.pi
#: A flange farther than this from the base is no pose of this cell.
MAX_TRANSLATION_M = 10.0


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    """Register ``bagbot calibrate``."""
    p = subparsers.add_parser(
        "calibrate",
        help="hand-eye calibration of the cell camera (ChArUco board on the flange)",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument(
        "--dir",
        metavar="DIR",
        help="images + samples.json (read, or written by --collect); not with --table",
    )
    p.add_argument(
        "--collect",
        metavar="POSES.toml",
        help="joint configurations to visit ([[pose]] q_rad = [...])",
    )
    p.add_argument("--host", help="robot PC running rosbridge_server (with --collect)")
    p.add_argument("--port", type=int, help="rosbridge port")
    add_link_options(p)
    p.add_argument("--driver", default=RealSettings().driver)
    p.add_argument(
        "--camera", default="realsense", help="camera source name (with --collect)"
    )
    p.add_argument(
        "--camera-option",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="camera source option, repeatable (e.g. serial=123, or color='shots/*.png' for files)",
    )
    p.add_argument(
        "--settle", type=float, default=1.0, help="seconds to wait at each pose"
    )
    p.add_argument(
        "--cell-config",
        metavar="TOML",
        help="cell config to update ([camera] is written)",
    )
    p.add_argument("--board", default="7x5", help="ChArUco squares XxY (default 7x5)")
    p.add_argument("--square", type=float, default=0.04, help="square side, m")
    p.add_argument("--marker", type=float, default=0.03, help="marker side, m")
    p.add_argument("--dictionary", default="DICT_5X5_100")
    p.add_argument("--method", default="best", choices=("best", *METHODS))
    p.add_argument("--yes", action="store_true", help="do not ask before each move")
    from bagbot.cli.calibrate_table import add_table_options

    add_table_options(p)
    calibrate_colours.add_arguments(p)
    p.set_defaults(func=run)


def _board(args: argparse.Namespace) -> BoardSpec:
    try:
        sx, sy = (int(v) for v in str(args.board).lower().split("x"))
    except ValueError:
        raise InvalidValueError(
            "--board", args.board, "squares as XxY, e.g. 7x5"
        ) from None
    if sx < 3 or sy < 3:
        raise InvalidValueError("--board", args.board, "at least 3x3 squares")
    flag_number("--square", args.square, 0.0, 1.0, low_open=True, unit=" m")
    flag_number("--marker", args.marker, 0.0, args.square, low_open=True, unit=" m")
    if args.marker >= args.square:
        raise InvalidValueError(
            "--marker", args.marker, f"less than --square {args.square:g} m"
        )
    try:
        return BoardSpec(sx, sy, args.square, args.marker, args.dictionary)
    except InvalidValueError as exc:
        flag = "--dictionary" if exc.name == "dictionary" else "--board"
        raise InvalidValueError(flag, exc.value, exc.expected) from None


def _read_json(path: Path) -> dict[str, Any]:
    """samples.json, every sample's numbers checked before any image is read."""
    if not path.exists():
        raise ConfigError(
            str(path), "file not found (run with --collect first, or write it)"
        )
    data = read_document(path, "calibration samples file (JSON)", "json")
    source = str(path)
    if not isinstance(data.get("samples"), list):
        raise ConfigError(source, 'expected {"intrinsics": {...}, "samples": [...]}')
    for k, entry in enumerate(data["samples"]):
        if not isinstance(entry, dict):
            raise ConfigError(source, "expected a table", key=f"samples[{k}]")
        image = entry.get("image")
        if not isinstance(image, str) or not image:
            raise ConfigError(
                source,
                f"{image!r} is not an image file name",
                key=f"samples[{k}].image",
            )
        if "q_rad" in entry:
            check_vector(
                source,
                f"samples[{k}].q_rad",
                entry["q_rad"],
                7,
                -MAX_JOINT_RAD,
                MAX_JOINT_RAD,
            )
        if "T_base_gripper" in entry:
            rows = entry["T_base_gripper"]
            key = f"samples[{k}].T_base_gripper"
            if not isinstance(rows, list) or len(rows) != 4:
                raise ConfigError(source, f"{rows!r} is not a 4x4 matrix", key=key)
            for row in rows:
                check_vector(source, key, row, 4, -MAX_TRANSLATION_M, MAX_TRANSLATION_M)
    return data


def _flange_pose(sample: dict[str, Any], model: Any, source: str) -> np.ndarray:
    if "T_base_gripper" in sample:
        T = np.asarray(sample["T_base_gripper"], dtype=float)
        if T.shape != (4, 4):
            raise ConfigError(
                source, f"T_base_gripper has shape {T.shape}, expected 4x4"
            )
        return T
    if "q_rad" in sample:
        return model().flange_pose(np.asarray(sample["q_rad"], dtype=float))
    raise ConfigError(source, "a sample needs T_base_gripper or q_rad")


def solve_directory(
    directory: Path, spec: BoardSpec, method: str
) -> tuple[Any, CameraIntrinsics, list[str]]:
    """Detect the board in every sample image and solve; returns (result, intrinsics, skipped)."""
    data = _read_json(directory / SAMPLES_FILE)
    source = str(directory / SAMPLES_FILE)
    intr = CameraIntrinsics.from_dict(
        data.get("intrinsics", {}), source=f"{source} intrinsics"
    )
    cache: list[Any] = []

    def model() -> Any:
        if not cache:
            from motion.model import RobotModel

            cache.append(RobotModel.load())
        return cache[0]

    samples, skipped = [], []
    for k, entry in enumerate(data["samples"]):
        where = f"sample {k} ({entry.get('image')})"
        image = cv2.imread(
            str(directory / str(entry.get("image", ""))), cv2.IMREAD_GRAYSCALE
        )
        if image is None:
            raise ConfigError(source, f"{where}: image cannot be read")
        try:
            det = detect_board(image, intr, spec, where)
        except BoardNotFoundError as exc:
            skipped.append(str(exc))
            continue
        samples.append(
            HandEyeSample(_flange_pose(entry, model, source), det.T_camera_target)
        )
    result = (
        best_of_methods(samples)
        if method == "best"
        else solve_eye_to_hand(samples, method)
    )
    return result, intr, skipped


def _load_poses(path: str) -> list[list[float]]:
    data = read_document(path, "calibration poses file (TOML)", "toml")
    poses = data.get("pose")
    if not isinstance(poses, list) or not poses:
        raise ConfigError(
            path, "expected [[pose]] tables with q_rad = [7 joint angles]", "pose"
        )
    out = []
    for k, entry in enumerate(poses):
        q = entry.get("q_rad") if isinstance(entry, dict) else None
        if not isinstance(q, list) or len(q) != 7:
            raise ConfigError(
                path, f"pose {k}: q_rad must list 7 joint angles in rad", "q_rad"
            )
        key = f"pose[{k}].q_rad"
        out.append(list(check_vector(path, key, q, 7, -MAX_JOINT_RAD, MAX_JOINT_RAD)))
    return out


def collect(args: argparse.Namespace, directory: Path) -> None:
    """Visit the poses with the arm and record images, joints and flange poses."""
    from bagbot.cli.execute_cmd import plan_joint_move
    from bagbot.real_driver import create_gated_driver
    from bagbot.registry import default_plugins
    from motion.model import RobotModel

    poses = _load_poses(args.collect)
    cfg = load_real_config(
        args.cell_config if Path(args.cell_config).exists() else None
    )
    plugins = default_plugins()
    camera = plugins.cameras.create(args.camera, **camera_options(args.camera_option))
    model = RobotModel.load(cfg.cell)  # the flange poses recorded with each image
    # the same safety gate as every other way to a driver
    driver = create_gated_driver(
        plugins,
        args.driver,
        cfg,
        host=args.host,
        port=args.port,
        tunnel=args.tunnel,
        ca_file=args.ca_file,
        insecure=args.insecure or None,  # given only when asked for
    )
    samples: list[dict[str, Any]] = []
    intrinsics: CameraIntrinsics | None = None
    camera.start()
    try:
        driver.connect()
        # only now: a refused link or a missing camera leaves no empty --dir behind
        directory.mkdir(parents=True, exist_ok=True)
        for k, q_target in enumerate(poses):
            plan = plan_joint_move(
                driver.joint_state().position, q_target, cfg.cell, f"pose {k}"
            )
            if plan is not None:
                print(describe_plan(plan, args.driver))
                if not args.yes and not console_confirm(
                    f"Move to calibration pose {k}?"
                ):
                    print(
                        f"stopped before pose {k}; {len(samples)} samples kept",
                        file=sys.stderr,
                    )
                    break
                driver.execute(plan)
            time.sleep(args.settle)
            frame = camera.read()
            intrinsics = frame.intrinsics or intrinsics
            q = driver.joint_state().position
            name = f"{k:03d}.png"
            cv2.imwrite(str(directory / name), frame.color_bgr)
            samples.append(
                {
                    "image": name,
                    "q_rad": q.tolist(),
                    "T_base_gripper": model.flange_pose(q).tolist(),
                }
            )
            print(f"pose {k}: recorded {name}")
    finally:
        driver.close()
        camera.stop()
    if intrinsics is None:
        raise ConfigError(args.camera, "the camera reported no intrinsics")
    (directory / SAMPLES_FILE).write_text(
        json.dumps({"intrinsics": intrinsics.to_dict(), "samples": samples}, indent=1)
    )


def run(args: argparse.Namespace) -> int:
    """Collect (optionally), solve, write the cell config, report the residual."""
    if args.colours is not None:  # the colours: bagbot/cli/calibrate_colours.py
        return calibrate_colours.run(args)
    for flag, dest in calibrate_colours.COLOUR_ONLY.items():
        value = getattr(args, dest)
        if value is not None:  # never silently ignored
            raise FlagUsageError(flag, "goes with --colours FRAME only", value)
    if args.table and (args.dir or args.collect):
        flag = "--dir" if args.dir else "--collect"
        raise FlagUsageError(
            "--table",
            f"cannot be given with {flag} (it measures the table plane)",
            True,
        )
    if not args.cell_config:  # required unless --colours
        raise FlagUsageError(
            "--cell-config",
            "is missing: the cell config TOML to update (or --colours FRAME)",
        )
    if args.table:  # the table plane: bagbot/cli/calibrate_table.py
        from bagbot.cli.calibrate_table import run_table

        return run_table(args)
    if not args.dir:
        raise FlagUsageError(
            "--dir", "is missing: a samples directory (or --table, or --colours FRAME)"
        )
    spec = _board(args)
    flag_number("--settle", args.settle, 0.0, 600.0, unit=" s")
    flag_number("--port", args.port, 1, 65535)
    directory = Path(args.dir)
    # Every input and the output are checked before the arm moves or a file is written.
    path = Path(args.cell_config)
    check_output_file("--cell-config", args.cell_config)
    existing: dict[str, Any] = {}
    if path.exists():
        existing = read_document(path, "cell config (TOML)", "toml")
        load_real_config(path)  # its [cell] and [camera] must be valid too
    if args.collect:
        if directory.exists() and not directory.is_dir():
            raise InvalidValueError("--dir", args.dir, "a folder (it is a file)")
        check_output_dir("--dir", args.dir)
        camera_options(args.camera_option)
        collect(args, directory)
    elif not directory.is_dir():
        raise InvalidValueError(
            "--dir", args.dir, "an existing folder with samples.json"
        )
    result, intr, skipped = solve_directory(directory, spec, args.method)
    path.write_text(dump_toml(update_cell_config(existing, result, intr, spec)))
    for line in skipped:
        print(f"skipped: {line}")
    fig = result.summary()
    t = result.T_base_camera[:3, 3]
    print(
        f"T_base_camera: camera at ({t[0]:.4f}, {t[1]:.4f}, {t[2]:.4f}) m; method {fig['method']}, "
        f"{fig['samples']} samples; residual rms {fig['rms_residual_mm']} mm (max {fig['max_residual_mm']}),"
        f" {fig['rms_residual_deg']} deg (max {fig['max_residual_deg']})"
    )
    print(f"wrote [camera] and [calibration] to {path}")
    return 0
