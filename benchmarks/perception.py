"""Benchmark: perceive one rendered RGB-D frame (every active state) at 640x480 and 1280x720.

Run: ``.venv/bin/python benchmarks/perception.py [--repeats N]``. Prints one
table: median and p99 wall time per perceive() call, and the renderer's time.
The issue's target is a median <= 3 ms at 640x480.
"""

from __future__ import annotations

import os
import sys

# This script is named like the package it measures: keep its own folder off
# sys.path so that ``import perception`` finds the package, not this file.
_HERE = os.path.dirname(os.path.abspath(__file__))
sys.path[:] = [p for p in sys.path if os.path.abspath(p or os.curdir) != _HERE]

import argparse  # noqa: E402
import statistics  # noqa: E402
import time  # noqa: E402
from collections.abc import Callable  # noqa: E402

import numpy as np  # noqa: E402

from bagbot.cli.arg_types import count  # noqa: E402
from perception import synthetic  # noqa: E402
from perception.geometry import CameraModel, default_camera  # noqa: E402
from perception.pipeline import Perceiver  # noqa: E402
from perception.profiles import BAG1  # noqa: E402
from perception.render import render_scene  # noqa: E402

SCENES = {
    "s0": synthetic.folded_scene,
    "s1": synthetic.expanded_scene,
    "s2": synthetic.opened_scene,
    "s3": synthetic.object_in_opening_scene,
}


def timings_ms(fn: Callable[[], object], repeats: int) -> list[float]:
    """Wall times (ms) of ``repeats`` calls of ``fn`` after 10 warm-up calls."""
    for _ in range(10):  # warm caches
        fn()
    out = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        out.append((time.perf_counter() - t0) * 1e3)
    return out


def camera_at(width: int, height: int) -> CameraModel:
    """The default cell camera at another resolution (same pose and field of view)."""
    base = default_camera()
    return CameraModel(base.intrinsics.scaled(width, height), base.T_base_camera)


def main() -> None:
    """Time perceive() per resolution and state; print one table."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=count(1), default=300)
    args = parser.parse_args()
    rows = []
    for width, height in ((640, 480), (1280, 720)):
        camera = camera_at(width, height)
        # The profile's m^2 areas are converted to each frame's pixels.
        perceiver = Perceiver(profile=BAG1, camera=camera)
        for name, build in SCENES.items():
            scene = build()
            frame = render_scene(
                scene, camera, noise_std_m=0.001, rng=np.random.default_rng(0)
            )
            obs = perceiver.perceive(frame)
            t = timings_ms(lambda f=frame, p=perceiver: p.perceive(f), args.repeats)
            r = timings_ms(
                lambda s=scene, c=camera: render_scene(s, c), args.repeats // 3
            )
            rows.append(
                (
                    f"{width}x{height}",
                    name,
                    obs.state.label,
                    statistics.median(t),
                    float(np.percentile(t, 99)),
                    statistics.median(r),
                )
            )
    print(
        f"{'frame':<10} {'scene':<5} {'state':<5} {'perceive median ms':>19} {'p99 ms':>8} {'render median ms':>17}"
    )
    for res, name, state, med, p99, rend in rows:
        print(f"{res:<10} {name:<5} {state:<5} {med:>19.2f} {p99:>8.2f} {rend:>17.2f}")
    # The machine may be shared: the load says how much the figures are disturbed.
    load = ", ".join(f"{x:.2f}" for x in os.getloadavg())
    print(f"load average {load} on {os.cpu_count()} CPUs; {args.repeats} repeats")


if __name__ == "__main__":
    main()
