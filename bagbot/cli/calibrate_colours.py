"""``bagbot calibrate --colours FRAME [--bag NAME]``: fit the HSV ranges from one colour frame.

The frame shows the known scene - the bag with its labels, the object and the
table - under the cell's light. The ranges of the bag, the labels and the
object are fitted (``perception.colour_fit``: k-means in HSV seeded by the
expected hues) and written to a bag profile TOML: ``[bag]`` (the profile named
by ``--bag``) and ``[perception.segmentation]`` (the six HSV bounds), other
tables of an existing file kept. Use it with
``bagbot perceive COLOR --bag FILE --settings FILE``. A PNG with the masks
overlaid is written for the user to check.
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

import cv2

from bagbot.cli.checks import check_output_file, flag_number
from perception.cameras.files import load_color
from perception.colour_fit import ColourFitSettings, fit_colours, mask_overlay
from perception.errors import ImageWriteError
from perception.handeye import dump_toml
from perception.profiles import load_profile
from perception.segmentation import segment
from plugins.checks import check_table, read_document
from plugins.errors import ConfigError, FlagUsageError, InvalidValueError

#: What an overlay can be written as (cv2.imwrite picks the codec by suffix).
OVERLAY_SUFFIXES = (".png", ".jpg", ".jpeg")
#: The profile --colours writes when --bag is not given.
DEFAULT_BAG = "bag1"

#: The flags of the colour fit (flag: attribute), refused without --colours.
COLOUR_ONLY = {
    "--out": "out",
    "--overlay": "overlay",
    "--bag": "bag",
    "--label-hue": "label_hue",
    "--object-hue": "object_hue",
}

#: The tables of a cell config (``bagbot calibrate`` writes them), never a profile's.
CELL_TABLES = {"cell", "camera", "driver", "gripper", "gate"}

#: The other modes of ``bagbot calibrate``, refused together with --colours.
OTHER_MODES = {
    "table": "--table",
    "dir": "--dir",
    "collect": "--collect",
    "cell_config": "--cell-config",
    "host": "--host",
}


def add_arguments(p: argparse.ArgumentParser) -> None:
    """The ``--colours`` options of ``bagbot calibrate``."""
    g = p.add_argument_group("colours (--colours FRAME)")
    g.add_argument(
        "--colours",
        metavar="FRAME",
        help="fit the bag, label and object HSV ranges from this colour image",
    )
    g.add_argument(
        "--bag", help=f"bag profile (name or TOML) to write (default {DEFAULT_BAG})"
    )
    g.add_argument(
        "--out",
        metavar="PROFILE.toml",
        help="profile file to write, a .toml (default: FRAME without its suffix "
        "+ .profile.toml, e.g. shot.png -> shot.profile.toml)",
    )
    g.add_argument(
        "--overlay",
        metavar="PNG",
        help="mask overlay to write, .png or .jpg (default: FRAME without its "
        "suffix + .masks.png, e.g. shot.png -> shot.masks.png)",
    )
    defaults = ColourFitSettings()
    g.add_argument(
        "--label-hue",
        type=float,
        help=f"expected label hue, OpenCV's 0..179 (default {defaults.label_hue:g})",
    )
    g.add_argument(
        "--object-hue",
        type=float,
        help=f"expected object hue, OpenCV's 0..179 (default {defaults.cube_hue:g})",
    )


def default_outputs(frame: str) -> tuple[Path, Path]:
    """(profile TOML, overlay PNG) next to ``frame``: its stem + .profile.toml / .masks.png."""
    path = Path(frame)
    return path.with_suffix(".profile.toml"), path.with_suffix(".masks.png")


def check_arguments(args: argparse.Namespace) -> tuple[Path, Path]:
    """Refuse a bad --colours line before anything is read or written; the two outputs."""
    if not args.colours.strip():
        raise InvalidValueError("--colours", args.colours, "a colour image file")
    for dest, flag in OTHER_MODES.items():
        if getattr(args, dest, None):
            raise FlagUsageError(
                flag,
                "cannot be given with --colours (the colour fit takes none of "
                f"{', '.join(OTHER_MODES.values())})",
                getattr(args, dest),
            )
    for flag, value in (
        ("--label-hue", args.label_hue),
        ("--object-hue", args.object_hue),
    ):
        flag_number(flag, value, 0.0, 179.0)  # before the image is read
    out_default, overlay_default = default_outputs(args.colours)
    out = args.out if args.out is not None else str(out_default)
    overlay = args.overlay if args.overlay is not None else str(overlay_default)
    # Both outputs are checked before the first is written: a refusal writes nothing.
    reads = {"--colours": args.colours, "--bag": args.bag}
    check_output_file("--out", out, (".toml",), inputs=reads)
    check_output_file("--overlay", overlay, OVERLAY_SUFFIXES, inputs=reads)
    _refuse_a_cell_config(out)
    return Path(out), Path(overlay)


def _refuse_a_cell_config(out: str) -> None:
    """An --out that holds a cell config's tables is not a profile: rewriting it would break it."""
    path = Path(out)
    if not path.is_file():
        return
    data = read_document(path, "bag profile (TOML)", "toml")
    foreign = sorted(set(data) & CELL_TABLES)
    if foreign:
        raise FlagUsageError(
            "--out",
            f"names a cell config ({path} holds [{'], ['.join(foreign)}]), not a bag "
            "profile; give another file",
            out,
        )


def _existing(path: Path) -> dict[str, Any]:
    """The tables of an existing profile (kept when it is rewritten), {} if none."""
    if not path.exists():
        return {}
    data = read_document(path, "bag profile (TOML)", "toml")
    # the tables merged into must be tables (checked before the fit, not after)
    perception = check_table(str(path), "perception", data.get("perception", {}))
    check_table(
        str(path), "perception.segmentation", perception.get("segmentation", {})
    )
    return data


def run(args: argparse.Namespace) -> int:
    """Fit, write the profile and the overlay, print the ranges."""
    out, overlay_path = check_arguments(args)
    profile = load_profile(args.bag or DEFAULT_BAG)
    color = load_color(args.colours)
    data = _existing(out)  # read (and refused if broken) before the long fit
    defaults = ColourFitSettings()
    hues = ColourFitSettings(
        defaults.label_hue if args.label_hue is None else args.label_hue,
        defaults.cube_hue if args.object_hue is None else args.object_hue,
    )
    fit = fit_colours(color, settings=hues)
    data["bag"] = profile.to_dict()
    perception = dict(data.get("perception", {}))
    perception["segmentation"] = {**perception.get("segmentation", {}), **fit.ranges()}
    data["perception"] = perception
    seg = segment(color, fit.segmentation)
    # The overlay first: cv2.imwrite can still fail (a full disk), and then no
    # profile has been written either.
    if not cv2.imwrite(str(overlay_path), mask_overlay(color, seg)):
        raise ImageWriteError(str(overlay_path), "cv2.imwrite could not write it")
    try:
        out.write_text(dump_toml(data), encoding="utf-8")
    except OSError as exc:
        overlay_path.unlink(missing_ok=True)
        raise ConfigError(str(out), f"cannot write: {exc.strerror or exc}") from None
    for name, value in fit.ranges().items():
        print(f"{name} = {value}")
    print(
        f"masks: bag {seg.bag_area_px:.0f} px, {len(seg.label_centroids_px)} labels, "
        f"object {seg.cube_area_px:.0f} px"
    )
    print(
        f"wrote [bag] and [perception.segmentation] to {out}; masks in {overlay_path}"
    )
    return 0
