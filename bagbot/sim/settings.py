"""The ``[sim]`` settings of the simulated bag world: bag, observer, planning, noise.

:class:`bagbot.config.RunConfig` holds one as ``config.sim``;
:class:`bagbot.sim.world.SimWorld` is built from it.
"""

from __future__ import annotations

import dataclasses
import math

from perception.profiles import BUILTIN_PROFILES, names_a_profile
from perception.sensing_error import D435_BASELINE_M, D435_FOCAL_PX, D435_SUBPIXEL
from plugins.checks import Section, check_choice, check_number, kept_absolute
from plugins.errors import ConfigError


def unknown_bag(bag: str) -> str:
    """The reason a bag setting that names no profile is refused."""
    known = ", ".join(BUILTIN_PROFILES)
    return (
        f"unknown bag profile {bag!r}; expected one of {known} or a profile TOML file"
    )


@dataclasses.dataclass(frozen=True)
class SimSettings(Section):
    """The simulated bag world.

    Attributes:
        bag: Bag profile name ("bag1", "bag2", "bag3").
        observer: "perception" renders RGB-D and runs the perception pipeline on
            it (as on the robot); "oracle" reads the state and points from the
            world's ground truth (tests, quick checks).
        planning: "full" plans every action with the motion planner and runs it
            on the dry-run driver; "skip" executes the action's pose points
            directly by the same primitive rule (same outcome code path).
        yaw_range_rad: Bag yaw on the table is uniform in +-this per episode
            (default pi: the whole circle; perception anchors its grids to the
            opening, so an index keeps its place on the bag at any yaw).
        position_range_m: Bag centre offset from the table centre, +-this (x, y).
        table_center_m: Nominal bag centre on the table (x, y), base frame.
        depth_noise_m: Extra depth noise of constant size (standard deviation,
            metres) on top of the stereo model; 0 by default.
        stereo_focal_px: Focal length of the depth imager in its own pixels
            (Intel's RMS model; default a D435 at its recommended 848x480,
            HFOV 90 deg: 424 px); 0 takes the frame's ``fx``.
        stereo_baseline_m: Stereo baseline (D435: 0.050 m).
        stereo_subpixel: RMS disparity error, pixels (Intel's typical 0.08);
            0 turns the stereo noise off.
        stereo_correlation_px: Sigma (pixels) of the smoothing of the noise
            field; 0 (default): independent per pixel, as Intel's RMS is
            defined over a plane fit with no correlation length given.
        handeye_translation_mm: Size of the hand-eye residual's translation:
            perception deprojects with a camera this far off the true one.
        handeye_rotation_mrad: Size of the hand-eye residual's rotation.
        outcome_noise: Scale of the noise on every outcome (1 = calibrated).
        roughness: Standard deviation of per-action offsets added to the
            response surfaces (0 = the smooth, calibrated sim; see
            bagbot/sim/roughness.py).
        roughness_seed: Seed of those offsets (the same rough bag in every run).
        planner_backend: QP backend of the motion planner ("osqp" or "placo").
    """

    SECTION = "sim"
    bag: str = "bag1"
    observer: str = "perception"
    planning: str = "full"
    yaw_range_rad: float = math.pi
    position_range_m: float = 0.04
    table_center_m: tuple[float, float] = (0.55, 0.0)
    depth_noise_m: float = 0.0
    stereo_focal_px: float = D435_FOCAL_PX
    stereo_baseline_m: float = D435_BASELINE_M
    stereo_subpixel: float = D435_SUBPIXEL
    stereo_correlation_px: float = 0.0
    # the pose error of the project's own rendered ChArUco calibration
    # (tests/robot/test_handeye.py: 2.2 mm, 2.6 mrad off the truth)
    handeye_translation_mm: float = 2.2
    handeye_rotation_mrad: float = 2.6
    outcome_noise: float = 1.0
    roughness: float = 0.0
    roughness_seed: int = 0
    planner_backend: str = "osqp"

    def __post_init__(self) -> None:
        src = "sim settings"
        if not isinstance(self.bag, str) or not self.bag:
            raise ConfigError(
                src, f"{self.bag!r} is not a bag profile name", key="sim.bag"
            )
        if not names_a_profile(self.bag):
            raise ConfigError(src, unknown_bag(self.bag), key="sim.bag")
        if self.bag not in BUILTIN_PROFILES:  # a profile file: the same from any folder
            object.__setattr__(self, "bag", kept_absolute(self.bag))
        check_choice(src, "sim.observer", self.observer, ("perception", "oracle"))
        check_choice(src, "sim.planning", self.planning, ("full", "skip"))
        check_choice(
            src, "sim.planner_backend", self.planner_backend, ("osqp", "placo")
        )
        check_number(src, "sim.yaw_range_rad", self.yaw_range_rad, 0.0, math.pi)
        check_number(src, "sim.position_range_m", self.position_range_m, 0.0, 0.2)
        check_number(src, "sim.depth_noise_m", self.depth_noise_m, 0.0, 0.05)
        check_number(src, "sim.stereo_focal_px", self.stereo_focal_px, 0.0, 1e5)
        check_number(src, "sim.stereo_baseline_m", self.stereo_baseline_m, 1e-3, 1.0)
        check_number(src, "sim.stereo_subpixel", self.stereo_subpixel, 0.0, 5.0)
        check_number(
            src, "sim.stereo_correlation_px", self.stereo_correlation_px, 0.0, 50.0
        )
        check_number(
            src, "sim.handeye_translation_mm", self.handeye_translation_mm, 0.0, 100.0
        )
        check_number(
            src, "sim.handeye_rotation_mrad", self.handeye_rotation_mrad, 0.0, 100.0
        )
        check_number(src, "sim.outcome_noise", self.outcome_noise, 0.0, 10.0)
        check_number(src, "sim.roughness", self.roughness, 0.0, 1.0)
        if (
            isinstance(self.roughness_seed, bool)
            or not isinstance(self.roughness_seed, int)
            or not 0 <= self.roughness_seed < 2**32
        ):
            raise ConfigError(
                src,
                f"{self.roughness_seed!r} is not an integer in [0, 2^32)",
                key="sim.roughness_seed",
            )
        center = tuple(self.table_center_m)
        if len(center) != 2:
            raise ConfigError(
                src, f"{center!r} is not (x, y)", key="sim.table_center_m"
            )
        for v in center:
            check_number(src, "sim.table_center_m", v, -2.0, 2.0)
        object.__setattr__(self, "table_center_m", tuple(float(v) for v in center))
