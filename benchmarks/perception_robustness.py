"""Benchmark: state accuracy of perception under perturbations, before and after issue 15.

Run: ``.venv/bin/python benchmarks/perception_robustness.py [--poses N] [--seed S]``.

Rendered RGB-D frames of every state (s0..s5; closed mouths with centroid
jitter, open ones gaping 2-6 cm, random bag position and a yaw within
+-0.35 rad except in the "any yaw" row) are perturbed - Gaussian blur, sensor
noise, brightness and white-balance shifts, JPEG quality 50, image scale
0.7-1.5, any yaw, partial occlusion by the gripper - and perceived by three
pipelines in the same run:

* ``before``: the pipeline before issue 15 (``PerceptionSettings.before_issue_15()``:
  the paper's pixels as printed, the area-only opening measure, the top-left
  grid layout), with the facts' HSV ranges;
* ``now``: today's defaults (m^2 profiles, the width rule, opening-anchored
  grids), with the facts' HSV ranges;
* ``now+fit``: today's defaults with HSV ranges fitted (``bagbot calibrate
  --colours``) from one frame of the known scene under that row's light.

One row per perturbation: the share of frames whose state is right. A second
table gives, for frames with labels (s1..s3) under any yaw, the worst distance
of an index's point from its place on the bag at yaw 0.
"""

from __future__ import annotations

import os
import sys

# The benchmarks folder holds a script named like the package: keep it off sys.path.
_HERE = os.path.dirname(os.path.abspath(__file__))
sys.path[:] = [p for p in sys.path if os.path.abspath(p or os.curdir) != _HERE]

import argparse  # noqa: E402
import math  # noqa: E402
import time  # noqa: E402
from collections.abc import Callable  # noqa: E402
from dataclasses import replace  # noqa: E402

import cv2  # noqa: E402
import numpy as np  # noqa: E402

from bagbot.cli.arg_types import count  # noqa: E402
from perception import synthetic as syn  # noqa: E402
from perception.colour_fit import fit_colours  # noqa: E402
from perception.frames import RGBDFrame  # noqa: E402
from perception.geometry import CameraModel, default_camera  # noqa: E402
from perception.pipeline import Perceiver, PerceptionSettings  # noqa: E402
from perception.render import Scene, render_scene  # noqa: E402
from plugins.states import TaskState as S  # noqa: E402

CAMERA = default_camera()
M_PER_PX = (1.17 - 0.01) / 615.0  # on the bag top through the default camera
Frame = tuple[S, RGBDFrame]
Perturb = Callable[[RGBDFrame, np.random.Generator], RGBDFrame]


def _scene(state: S, rng: np.random.Generator, yaw_range: float) -> Scene:
    """A random scene of ``state``: bag pose, mouth, label jitter (up to 4 px)."""
    yaw = float(rng.uniform(-yaw_range, yaw_range))
    centre = (0.55 + rng.uniform(-0.04, 0.04), rng.uniform(-0.04, 0.04))
    kw = {"yaw_rad": yaw, "center": centre}
    if state == S.FOLDED:
        scene = syn.folded_scene(**kw)
    elif state == S.EXPANDED:
        scene = syn.flat_bag_scene(gape_m=float(rng.uniform(0.0, 0.0015)), **kw)
    elif state in (S.OPENED, S.OBJECT_IN_OPENING):
        scene = syn.flat_bag_scene(gape_m=float(rng.uniform(0.02, 0.06)), **kw)
        if state == S.OBJECT_IN_OPENING:
            mouth = scene.label_points_m.mean(axis=0)
            scene = replace(scene, cube_center_m=(float(mouth[0]), float(mouth[1])))
    elif state == S.SUCCESS:
        return Scene()
    else:
        return Scene(cube_center_m=(0.55 + rng.uniform(-0.05, 0.05), 0.0))
    n = len(scene.label_points_m)
    if n:
        r = 4.0 * M_PER_PX * np.sqrt(rng.uniform(0, 1, n))
        a = rng.uniform(0, 2 * math.pi, n)
        scene.label_points_m = scene.label_points_m + np.column_stack(
            [r * np.cos(a), r * np.sin(a)]
        )
    return scene


def _colour(frame: RGBDFrame, color: np.ndarray) -> RGBDFrame:
    return RGBDFrame(color, frame.depth_m, frame.intrinsics, frame.timestamp_s)


def _light(gains: tuple[float, float, float], brightness: float) -> Perturb:
    def apply(frame: RGBDFrame, rng: np.random.Generator) -> RGBDFrame:
        x = frame.color_bgr.astype(np.float32) * np.array(gains, np.float32)
        return _colour(frame, np.clip(x * brightness, 0, 255).astype(np.uint8))

    return apply


def _blur(sigma: float) -> Perturb:
    def apply(frame: RGBDFrame, rng: np.random.Generator) -> RGBDFrame:
        return _colour(frame, cv2.GaussianBlur(frame.color_bgr, (0, 0), sigma))

    return apply


def _noise(frame: RGBDFrame, rng: np.random.Generator) -> RGBDFrame:
    """Colour sensor noise (sigma 8 of 255) and depth noise (sigma 2 mm)."""
    x = frame.color_bgr.astype(np.float32) + rng.normal(0, 8.0, frame.color_bgr.shape)
    depth = frame.depth_m + rng.normal(0, 0.002, frame.depth_m.shape).astype(np.float32)
    return RGBDFrame(
        np.clip(x, 0, 255).astype(np.uint8), np.maximum(depth, 0), frame.intrinsics
    )


def _jpeg(frame: RGBDFrame, rng: np.random.Generator) -> RGBDFrame:
    ok, data = cv2.imencode(".jpg", frame.color_bgr, [cv2.IMWRITE_JPEG_QUALITY, 50])
    assert ok
    return _colour(frame, cv2.imdecode(data, cv2.IMREAD_COLOR))


def _occlude(frame: RGBDFrame, rng: np.random.Generator) -> RGBDFrame:
    """A grey gripper (palm and two fingers, seen from above) over part of the bag."""
    color, depth = frame.color_bgr.copy(), frame.depth_m.copy()
    h, w = depth.shape
    cx, cy = rng.uniform(0.35 * w, 0.65 * w), rng.uniform(0.3 * h, 0.7 * h)
    angle = rng.uniform(0, 180)
    parts = [((0, 0), (70, 40)), ((-25, 45), (14, 60)), ((25, 45), (14, 60))]
    for (dx, dy), size in parts:
        c, s = math.cos(math.radians(angle)), math.sin(math.radians(angle))
        centre = (cx + c * dx - s * dy, cy + s * dx + c * dy)
        box = cv2.boxPoints((centre, size, angle)).astype(np.int32)
        cv2.fillPoly(color, [box], (70, 70, 70))
        cv2.fillPoly(depth, [box], 0.6)
    return RGBDFrame(color, depth, frame.intrinsics)


def _scaled_camera(factor: float) -> CameraModel:
    k = CAMERA.intrinsics
    w, h = round(k.width * factor), round(k.height * factor)
    return CameraModel(k.scaled(w, h), CAMERA.T_base_camera)


def _frames(
    rng: np.random.Generator,
    poses: int,
    perturb: Perturb | None,
    camera: CameraModel = CAMERA,
    yaw_range: float = 0.35,
) -> list[Frame]:
    out = []
    for state in S:
        for _ in range(poses):
            frame = render_scene(_scene(state, rng, yaw_range), camera, 0.0005, rng)
            out.append((state, perturb(frame, rng) if perturb else frame))
    return out


def _accuracy(perceiver: Perceiver, frames: list[Frame]) -> float:
    return sum(perceiver.perceive(f).state == s for s, f in frames) / len(frames)


def _fitted(perturb: Perturb | None, camera: CameraModel, rng) -> Perceiver:
    """Today's pipeline with colours fitted from one frame of the known scene."""
    known = render_scene(syn.opened_scene(), camera)
    known = perturb(known, rng) if perturb else known
    seg = fit_colours(known.color_bgr).segmentation
    return Perceiver(PerceptionSettings(segmentation=seg), camera=camera)


def rows(poses: int, seed: int) -> list[tuple[str, float, float, float]]:
    """(perturbation, before, now, now+fit) state accuracies."""
    table: list[tuple[str, Perturb | None, float, float]] = [
        ("none", None, 1.0, 0.35),
        ("blur sigma 1 px", _blur(1.0), 1.0, 0.35),
        ("blur sigma 2 px", _blur(2.0), 1.0, 0.35),
        ("sensor noise (colour 8, depth 2 mm)", _noise, 1.0, 0.35),
        ("brightness x0.7", _light((1, 1, 1), 0.7), 1.0, 0.35),
        ("brightness x1.3", _light((1, 1, 1), 1.3), 1.0, 0.35),
        ("white balance warm (B1.3 R0.7)", _light((1.3, 1, 0.7), 1.0), 1.0, 0.35),
        ("white balance cool (B0.7 R1.3)", _light((0.7, 1, 1.3), 1.0), 1.0, 0.35),
        ("warm and dim x0.7", _light((1.3, 1, 0.7), 0.7), 1.0, 0.35),
        ("JPEG quality 50", _jpeg, 1.0, 0.35),
        ("scale 0.7 (448x336)", None, 0.7, 0.35),
        ("scale 1.5 (960x720)", None, 1.5, 0.35),
        ("any yaw", None, 1.0, math.pi),
        ("gripper occlusion", _occlude, 1.0, 0.35),
    ]
    out = []
    for name, perturb, scale, yaw_range in table:
        rng = np.random.default_rng(seed)
        camera = CAMERA if scale == 1.0 else _scaled_camera(scale)
        frames = _frames(rng, poses, perturb, camera, yaw_range)
        before = Perceiver(PerceptionSettings.before_issue_15(), camera=camera)
        now = Perceiver(camera=camera)
        fit = _fitted(perturb, camera, rng)
        out.append(
            (
                name,
                _accuracy(before, frames),
                _accuracy(now, frames),
                _accuracy(fit, frames),
            )
        )
    return out


def index_drift_cm(settings: PerceptionSettings, yaws: int = 24) -> dict[str, float]:
    """Worst distance (cm) of an index's point from its bag-frame place at yaw 0."""
    builds = {
        "s1": syn.expanded_scene,
        "s2": syn.opened_scene,
        "s3": syn.object_in_opening_scene,
    }
    out = {}
    for label, build in builds.items():
        ref = None
        worst = 0.0
        for k in range(yaws):
            yaw = 2 * math.pi * k / yaws
            obs = Perceiver(settings, camera=CAMERA).perceive(
                render_scene(build(yaw_rad=yaw), CAMERA)
            )
            pts = list(obs.complementary_points)
            if label != "s2":
                pts = list(obs.primary_points) + pts
            xy = np.array([p.position_m[:2] for p in pts]) - np.asarray(
                syn.BAG_CENTER_M
            )
            c, s = math.cos(yaw), math.sin(yaw)
            uv = xy @ np.array([[c, -s], [s, c]])
            if ref is None:
                ref = uv
            worst = max(worst, float(np.linalg.norm(uv - ref, axis=1).max()))
        out[label] = 100 * worst
    return out


def main() -> None:
    """Print the robustness table and the index-drift table."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--poses", type=count(1), default=8, help="frames per state per row"
    )
    parser.add_argument("--seed", type=count(0), default=0)
    args = parser.parse_args()
    t0 = time.perf_counter()
    table = rows(args.poses, args.seed)
    n = args.poses * len(S)
    print(
        f"State accuracy, {n} rendered frames per row ({args.poses} per state s0..s5)"
    )
    print(f"{'perturbation':38s} {'before':>7s} {'now':>7s} {'now+fit':>8s}")
    for name, before, now, fit in table:
        print(f"{name:38s} {before:7.1%} {now:7.1%} {fit:8.1%}")
    print()
    print("Index drift under any yaw (24 yaws): worst bag-frame distance, cm")
    old = index_drift_cm(PerceptionSettings.before_issue_15())
    new = index_drift_cm(PerceptionSettings())
    print(f"{'state':8s} {'before':>8s} {'now':>8s}")
    for label in old:
        print(f"{label:8s} {old[label]:8.2f} {new[label]:8.2f}")
    print(f"\n{time.perf_counter() - t0:.0f} s, load average {os.getloadavg()[0]:.1f}")


if __name__ == "__main__":
    main()
