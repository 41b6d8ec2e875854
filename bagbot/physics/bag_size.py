"""The physics bag's size: the run's bag profile's width and opening (Table 5).

Perception judges the frames with the profile's areas, so a physics bag of
another size would be judged by the wrong ones. ``[physics] bag_width_m`` and
``bag_opening_m`` left at 0 take the profile's size, so ``--bag bag2`` (and
``bagbot evaluate RUN --bag bag2``) builds Bag 2's cloth; a value given is
checked against the profile. This module needs no mujoco: the world factory
runs the check before any world is built (``bagbot experiment`` before its
first row, for every bag it evaluates on).
"""

from __future__ import annotations

import dataclasses

from bagbot.physics.settings import (
    BOUNDS,
    DEFAULT_BAG_SIZE_M,
    PROFILE_SIZES,
    PhysicsSettings,
)
from perception.profiles import BagProfile
from plugins.errors import ConfigError

#: How far the physics bag's width and mouth may differ from the profile's, m.
BAG_SIZE_TOLERANCE_M = 0.01


def sized_for_bag(
    settings: PhysicsSettings, profile: BagProfile | None
) -> PhysicsSettings:
    """``settings`` with the bag's width and opening, m, decided (see module docstring).

    A size left at 0 takes the profile's; one the profile does not give (0),
    or no profile, is Bag 1's (:data:`DEFAULT_BAG_SIZE_M`). ConfigError (key
    ``sim.bag``) when the profile cannot be modelled, its size is out of the
    model's range, or a given size is not the profile's.
    """
    given = (settings.bag_width_m, settings.bag_opening_m)
    have = (profile.width_m, profile.opening_length_m) if profile else (0.0, 0.0)
    if profile is not None:
        check_bag_size(settings, profile)
        _check_in_range(profile, given, have)
    # field by field: a profile that gives only its width keeps it
    source = tuple(
        h if h > 0 else d for h, d in zip(have, DEFAULT_BAG_SIZE_M, strict=True)
    )
    width, opening = (g or s for g, s in zip(given, source, strict=True))
    if opening > width + BAG_SIZE_TOLERANCE_M:  # one given, the other the profile's
        raise ConfigError(
            "physics settings",
            f"the physics bag would be {width:g} m wide with a {opening:g} m "
            f"opening; expected an opening no longer than the width (it runs "
            "along it): set both bag_width_m and bag_opening_m, or neither",
            key="physics.bag_opening_m",
        )
    opening = min(opening, width)  # within the tolerance: the whole top edge
    return dataclasses.replace(settings, bag_width_m=width, bag_opening_m=opening)


def _check_in_range(
    profile: BagProfile, given: tuple[float, float], have: tuple[float, float]
) -> None:
    """ConfigError (``sim.bag``) when a size the profile decides is outside ``[physics]``'s range for it."""
    for key, g, h in zip(PROFILE_SIZES, given, have, strict=True):
        low, high, _ = BOUNDS[key]
        if not g and h > 0 and not low <= h <= high:
            raise ConfigError(
                "physics settings",
                f"bag {profile.name!r} gives {key} = {h:g}; the physics bag takes "
                f"{low:g} to {high:g} m: use another bag or set physics.{key}",
                key="sim.bag",
            )


def check_bag_size(settings: PhysicsSettings, profile: BagProfile) -> None:
    """ConfigError unless the profile can be modelled and a given size is its (Table 5).

    A size the profile does not give (0) is not checked. The model's mouth
    runs along its width, so a profile whose opening is longer than its width
    cannot be modelled. A ``[physics]`` size left at 0 is the profile's.
    """
    width, opening = profile.width_m, profile.opening_length_m
    if width > 0 and opening > width + BAG_SIZE_TOLERANCE_M:
        raise ConfigError(
            "physics settings",
            f"bag {profile.name!r} has a {opening:g} m opening along a {width:g} m "
            "width; the physics bag's mouth runs along its width, so it cannot be "
            "modelled (bag1 and bag2 can)",
            key="sim.bag",
        )
    wrong = [
        f"{key} = {value:g}"
        for key, value, want in (
            ("bag_width_m", settings.bag_width_m, width),
            ("bag_opening_m", settings.bag_opening_m, opening),
        )
        if value and want > 0 and abs(value - want) > BAG_SIZE_TOLERANCE_M
    ]
    if wrong:
        raise ConfigError(
            "physics settings",
            f"bag {profile.name!r} is {width:g} m wide with a {opening:g} m opening "
            "(0: not given), "
            f"but [physics] sets {' and '.join(wrong)}: leave bag_width_m and "
            "bag_opening_m out (0: the bag's own size) or set them to the bag's",
            key="sim.bag",
        )
