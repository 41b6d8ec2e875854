"""Plugin of the real cell: registers the "real" world.

The factory is :func:`bagbot.real_world.make_real_world`, called as
``factory(config=RunConfig, seed=int, plugins=PluginSet, **options)``: the
camera, driver and gripper come from the plugin set it is handed. The options are camera,
driver, gripper, host, port, gripper_port, cell_config, bag, yes (see
docs/running-on-the-robot.md).
"""

from __future__ import annotations

from plugins.hookspecs import Register, hookimpl
from plugins.lazy import LazyFactory

#: The real cell; its module (and the drivers) load only when it is made.
make_real_world = LazyFactory("bagbot.real_world", "make_real_world")


@hookimpl
def register_worlds(register: Register) -> None:
    """Register the real cell ("real")."""
    register(
        "real",
        make_real_world,
        description="the real cell: RealSense camera, iiwa through lbr-ros2, Robotiq gripper",
    )
