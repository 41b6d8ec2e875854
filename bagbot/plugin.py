"""Built-in plugin of the application: registers worlds.

A world factory is called as ``factory(config=RunConfig, seed=int,
plugins=PluginSet)`` (see :func:`bagbot.run_parts.make_world`) and returns a
:class:`bagbot.world.World`.
"""

from __future__ import annotations

from typing import Any

from plugins.hookspecs import Register, hookimpl


def make_sim_world(config: Any = None, seed: int = 0, plugins: Any = None) -> Any:
    """The simulated bag world of ``config.sim`` (defaults without a config).

    ``plugins`` is accepted as every world factory's is; the sim needs none.
    """
    from bagbot.sim.world import SimWorld

    if config is None:
        return SimWorld(None, seed=seed)
    # the hand-eye residual belongs to the cell: a run's training and
    # evaluation worlds (different seeds) share the run's
    return SimWorld(config.sim, seed=seed, cell_seed=config.train.seed)


def make_mujoco_world(config: Any = None, seed: int = 0) -> Any:
    """The physics world (MuJoCo; the ``[physics]`` extra) of ``config``."""
    from bagbot.physics.factory import make_physics_world

    return make_physics_world(config, seed)


def check_mujoco_config(config: Any) -> None:
    """What the physics world would refuse in ``config``, without building it."""
    from bagbot.physics.factory import check_physics_config

    check_physics_config(config)


# read from the registry by `bagbot experiment` before its first row
make_mujoco_world.check_config = check_mujoco_config  # type: ignore[attr-defined]


@hookimpl
def register_worlds(register: Register) -> None:
    """Register the simulated world ("sim") and the physics world ("mujoco")."""
    register(
        "sim",
        make_sim_world,
        description="simulated bag: hidden response surfaces, RGB-D renderer, dry-run arm",
    )
    register(
        "mujoco",
        make_mujoco_world,
        description="physics: MuJoCo iiwa, gripper, cube and cloth bag; rendered RGB-D",
    )
