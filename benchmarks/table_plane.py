"""The table-plane fit on rendered depth: accuracy over random planes, and time per frame.

Run: ``.venv/bin/python benchmarks/table_plane.py [--planes 50] [--noise-mm 2]
[--stereo] [--threshold-mm 12]``.
Each plane gets a random height (+-20 mm), tilt (0..4 deg) and tilt direction;
an opened bag and the cube lie on it; the frame is rendered through the
default camera with Gaussian depth noise of one size (``--noise-mm``) or, with
``--stereo``, the sim's D435 stereo model (``perception.sensing_error``: RMS
growing with the square of each pixel's depth, 5.2 mm at 1.17 m), and fitted by
``perception.table_plane.measure_table`` (``--threshold-mm`` overrides its
inlier threshold). Prints the worst and median errors
of the height at the workspace centre and of the tilt, the inlier fraction,
the RMS residual, and the fit's time (median, p99).
"""

from __future__ import annotations

import os
import sys

# benchmarks/perception.py is named like the package: keep this folder off
# sys.path so that ``import perception`` finds the package.
_HERE = os.path.dirname(os.path.abspath(__file__))
sys.path[:] = [p for p in sys.path if os.path.abspath(p or os.curdir) != _HERE]

import argparse  # noqa: E402
import time  # noqa: E402

import numpy as np  # noqa: E402

from bagbot.cli.arg_types import count, number  # noqa: E402
from perception import synthetic  # noqa: E402
from perception.geometry import default_camera  # noqa: E402
from perception.render import render_scene  # noqa: E402
from perception.sensing_error import StereoDepthNoise  # noqa: E402
from perception.table_plane import (  # noqa: E402
    TableFitSettings,
    camera_over_table,
    measure_table,
)

CENTRE = (0.55, 0.0)


def main() -> None:
    """Fit random planes and print the table."""
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--planes", type=count(1), default=50)
    parser.add_argument("--noise-mm", type=number(0.0, 100.0), default=2.0)
    parser.add_argument(
        "--stereo", action="store_true", help="D435 stereo noise instead of --noise-mm"
    )
    parser.add_argument(
        "--threshold-mm",
        type=number(0.0, 1000.0, low_open=True),
        default=None,
        help="RANSAC inlier threshold",
    )
    parser.add_argument("--seed", type=count(0), default=0)
    args = parser.parse_args()
    settings = TableFitSettings()
    if args.threshold_mm is not None:
        settings = TableFitSettings(inlier_threshold_m=args.threshold_mm / 1000.0)
    stereo = StereoDepthNoise() if args.stereo else None
    noise_m = 0.0 if args.stereo else args.noise_mm / 1000.0
    rng = np.random.default_rng(args.seed)
    cam = default_camera()
    dz, dtilt, inliers, rms, times = [], [], [], [], []
    for _ in range(args.planes):
        height = rng.uniform(-0.02, 0.02)
        tilt = rng.uniform(0.0, 4.0)
        azimuth = rng.uniform(0.0, 360.0)
        scene = synthetic.opened_scene(center=tuple(rng.uniform(-0.05, 0.05, 2)))
        scene.cube_center_m = (0.0, 0.3)
        frame = render_scene(
            scene,
            camera_over_table(cam, height, tilt, azimuth, CENTRE),
            noise_std_m=noise_m,
            rng=rng,
            stereo_noise=stereo,
        )
        start = time.perf_counter()
        plane = measure_table(frame, cam, settings)
        times.append(time.perf_counter() - start)
        dz.append(abs(plane.height_at(*CENTRE) - height) * 1000.0)
        dtilt.append(abs(plane.tilt_deg - tilt))
        inliers.append(plane.inlier_fraction)
        rms.append(plane.rms_residual_m * 1000.0)
    ms = np.array(times) * 1000.0
    noise = "D435 stereo model" if args.stereo else f"{args.noise_mm:g} mm"
    print(
        f"{args.planes} planes, 640x480, depth noise {noise}, inlier threshold "
        f"{settings.inlier_threshold_m * 1000:g} mm, load average {os.getloadavg()[0]:.1f}"
    )
    print(f"{'figure':<28}{'median':>10}{'worst':>10}")
    rows = [
        ("height error at centre, mm", np.median(dz), np.max(dz)),
        ("tilt error, deg", np.median(dtilt), np.max(dtilt)),
        ("inlier fraction", np.median(inliers), np.min(inliers)),
        ("rms residual, mm", np.median(rms), np.max(rms)),
        ("fit time, ms (worst: p99)", np.median(ms), np.percentile(ms, 99)),
    ]
    for name, median, worst in rows:
        print(f"{name:<28}{median:>10.4f}{worst:>10.4f}")


if __name__ == "__main__":
    main()
