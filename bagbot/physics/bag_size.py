"""The physics bag against the run's bag profile: the same width and opening (Table 5).

Perception judges the frames with the profile's areas, so a physics bag of
another size would be judged by the wrong ones. This module needs no mujoco:
the world factory runs the check before any world is built (``bagbot
experiment`` before its first row, for every bag it evaluates on).
"""

from __future__ import annotations

from bagbot.physics.settings import PhysicsSettings
from perception.profiles import BagProfile
from plugins.errors import ConfigError

#: How far the physics bag's width and mouth may differ from the profile's, m.
BAG_SIZE_TOLERANCE_M = 0.01


def check_bag_size(settings: PhysicsSettings, profile: BagProfile) -> None:
    """ConfigError unless the modelled bag has the profile's width and mouth (Table 5).

    Perception judges the frames with the profile's areas; a physics bag of
    another size would be judged by the wrong ones. A profile that gives no
    size (0) is not checked. The model's mouth runs along its width, so a
    profile whose opening is longer than its width cannot be modelled.
    """
    width, opening = profile.width_m, profile.opening_length_m
    if width <= 0 or opening <= 0:
        return
    if opening > width + BAG_SIZE_TOLERANCE_M:
        raise ConfigError(
            "physics settings",
            f"bag {profile.name!r} has a {opening:g} m opening along a {width:g} m "
            "width; the physics bag's mouth runs along its width, so it cannot be "
            "modelled (bag1 and bag2 can)",
            key="sim.bag",
        )
    if (
        abs(width - settings.bag_width_m) > BAG_SIZE_TOLERANCE_M
        or abs(opening - settings.bag_opening_m) > BAG_SIZE_TOLERANCE_M
    ):
        raise ConfigError(
            "physics settings",
            f"bag {profile.name!r} is {width:g} m wide with a {opening:g} m opening, "
            f"the physics bag {settings.bag_width_m:g} m with {settings.bag_opening_m:g} m: "
            f"set [physics] bag_width_m = {width:g} and bag_opening_m = {opening:g}",
            key="sim.bag",
        )
