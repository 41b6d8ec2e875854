"""Built-in plugin of the perception wing: bag profiles and camera sources.

Bag profiles are registered as :class:`~perception.profiles.BagProfile`
values (``plugins.bag_profiles.get("bag1")`` returns the profile itself);
cameras as factories taking keyword arguments (``plugins.cameras.create(
"files", color="frame.png")``).
"""

from __future__ import annotations

from perception.profiles import BUILTIN_PROFILES
from plugins.hookspecs import Register, hookimpl


@hookimpl
def register_bag_profiles(register: Register) -> None:
    """The paper's Table 5 bags: bag1, bag2, bag3."""
    for profile in BUILTIN_PROFILES.values():
        register(
            profile.name,
            profile,
            description=(
                f"{profile.material} bag, {profile.width_m * 100:.0f} cm wide, "
                f"A_th={profile.area_threshold_px:.0f} A_oth={profile.opening_threshold_px:.0f} "
                f"A_bmax={profile.bag_area_max_px:.0f} A_omax={profile.opening_area_max_px:.0f} px"
            ),
        )


@hookimpl
def register_cameras(register: Register) -> None:
    """Image files and Intel RealSense (pyrealsense2, imported on start)."""
    from perception.cameras.files import FileCamera
    from perception.cameras.realsense import RealSenseCamera

    register(
        "files", FileCamera, description="colour PNG/JPG (+ depth PNG mm / .npy m)"
    )
    register(
        "realsense",
        RealSenseCamera,
        description="Intel RealSense colour + depth aligned to colour (pyrealsense2)",
    )
