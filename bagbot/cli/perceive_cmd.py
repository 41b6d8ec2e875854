"""``bagbot perceive``: classify one frame from files and show its pose points."""

from __future__ import annotations

import argparse
import dataclasses
import json
from pathlib import Path

import cv2

from bagbot import registry
from bagbot.cli.checks import check_output_file
from perception.cameras.files import load_frame
from perception.errors import (
    FrameError,
    ImageReadError,
    ImageWriteError,
    MissingIntrinsicsError,
)
from perception.geometry import CameraSettings
from perception.overlay import draw_overlay
from perception.pipeline import Perceiver, PerceptionSettings
from perception.profiles import BagProfile, load_profile
from plugins.errors import InvalidValueError
from plugins.states import TaskState


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    """Register ``bagbot perceive``."""
    parser = subparsers.add_parser(
        "perceive",
        help="classify one RGB-D frame (state, areas, pose points)",
        description=(
            "Read a colour image (and optionally depth + intrinsics), classify the "
            "task state and compute the afforded pose points. Without depth the "
            "points have pixel coordinates only."
        ),
    )
    parser.add_argument("color", metavar="COLOR", help="colour image (PNG/JPG)")
    parser.add_argument("--depth", help="depth: 16-bit PNG in mm or .npy in metres")
    parser.add_argument(
        "--intrinsics", metavar="K.json", help="intrinsics JSON (needed with --depth)"
    )
    parser.add_argument(
        "--bag",
        default="bag1",
        help="bag profile name (bag1, bag2, bag3) or a TOML file",
    )
    parser.add_argument(
        "--camera",
        metavar="CAMERA.toml",
        help="camera pose TOML ([camera] table); default: the overhead cell camera",
    )
    parser.add_argument(
        "--settings",
        metavar="PERCEPTION.toml",
        help="perception settings TOML ([perception] table)",
    )
    parser.add_argument(
        "--method",
        choices=("polygon", "paper"),
        help="opening-area method (overrides settings)",
    )
    parser.add_argument(
        "--previous",
        metavar="STATE",
        help="the state before the last action (s0..s3); a frame without the bag "
        "after s0..s2 is then an error (only a carry from s3 removes the bag)",
    )
    parser.add_argument(
        "--json", action="store_true", help="print the observation as JSON"
    )
    parser.add_argument(
        "--overlay",
        metavar="OUT.png",
        help="write the image with masks, contours, polygon, points and state",
    )
    parser.set_defaults(func=run)


def _profile(name: str) -> BagProfile:
    profiles = registry.default_plugins().bag_profiles
    if name in profiles:
        return profiles.get(name)
    return load_profile(name)


def _previous_state(text: str | None) -> TaskState | None:
    """The --previous state, which must be an active state (s0..s3)."""
    if text is None:
        return None
    try:
        state = TaskState.parse(text)
    except InvalidValueError:
        raise InvalidValueError("--previous", text, "an active state s0..s3") from None
    if state.is_terminal:
        raise InvalidValueError("--previous", text, "an active state s0..s3")
    return state


def run(args: argparse.Namespace) -> int:
    """Perceive the frame; print text or JSON; write the overlay if asked."""
    if args.depth and not args.intrinsics:
        raise MissingIntrinsicsError(f"--depth {args.depth} needs --intrinsics K.json")
    check_output_file(
        "--overlay",
        args.overlay,
        inputs={
            "COLOR": args.color,
            "--depth": args.depth,
            "--intrinsics": args.intrinsics,
            "--camera": args.camera,
            "--settings": args.settings,
            "--previous": args.previous,
            "--bag": args.bag,
        },
    )
    if args.overlay and not cv2.haveImageWriter(args.overlay):
        raise InvalidValueError(
            "--overlay", args.overlay, "a name with an image writer (.png or .jpg)"
        )
    previous = _previous_state(args.previous)
    # Every given file is read (and checked) before the frame is looked at.
    settings = (
        PerceptionSettings.from_toml(args.settings)
        if args.settings
        else PerceptionSettings()
    )
    if args.method:
        settings = dataclasses.replace(settings, opening_method=args.method)
    cam_settings = (
        CameraSettings.from_toml(args.camera) if args.camera else CameraSettings()
    )
    profile = _profile(args.bag)
    try:
        frame = load_frame(args.color, args.depth, args.intrinsics)
    except FrameError as exc:  # name the file the bad array came from
        path = args.depth if exc.field.startswith("depth") else args.color
        raise ImageReadError(path, str(exc)) from None
    # Without intrinsics the points are pixel-only; the camera pose is unused.
    camera = cam_settings.model(frame.intrinsics) if frame.intrinsics else None
    analysis = Perceiver(settings, profile, camera).analyze(frame, previous)
    obs = analysis.observation
    if args.overlay:
        out = Path(args.overlay)
        if not cv2.imwrite(str(out), draw_overlay(frame.color_bgr, analysis)):
            raise ImageWriteError(
                str(out), "cv2.imwrite failed (does the folder exist?)"
            )
    if args.json:
        data = obs.to_dict()
        data["rule"] = obs.extras["rule"]
        data["positions"] = obs.extras["positions"]
        print(json.dumps(data, indent=2))
        return 0
    print(f"state        {obs.state.label} ({obs.state.name})")
    print(f"bag area     {obs.bag_area_px:.0f} px")
    print(
        f"opening area {obs.opening_area_px:.0f} px ({obs.extras['n_labels']} labels, {settings.opening_method})"
    )
    print(f"cube area    {obs.cube_area_px:.0f} px")
    print(
        f"rule         {obs.extras['rule']}"
        + (" (Eq. 1)" if obs.extras["eq1"] else " (added rule)")
    )
    print(f"reason       {obs.reason}")
    print(
        f"points       P_s {len(obs.primary_points)}, D_s {len(obs.complementary_points)} ({obs.extras['positions']})"
    )
    for name, points in (("P", obs.primary_points), ("D", obs.complementary_points)):
        for i, p in enumerate(points):
            base = (
                ""
                if p.position_m is None
                else "  base " + " ".join(f"{c:+.3f}" for c in p.position_m) + " m"
            )
            print(
                f"  {name}[{i}] {p.label:<6} px ({p.pixel_uv[0]:.1f}, {p.pixel_uv[1]:.1f}){base}"
            )
    if args.overlay:
        print(f"overlay      {args.overlay}")
    return 0
