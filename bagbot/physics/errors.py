"""The physics world's errors: no mujoco package, no GL backend that renders offscreen, a diverged simulation.

They import nothing of mujoco, so the factory and the CLI can raise and name
them on a machine without the ``[physics]`` extra.
"""

from __future__ import annotations

from plugins.errors import BagbotError, PluginError


class PhysicsUnavailableError(PluginError):
    """The ``mujoco`` package (the ``[physics]`` extra) is not installed."""

    def __init__(self) -> None:
        self.package = "mujoco"
        super().__init__(
            "world mujoco",
            "needs the mujoco package, not installed: pip install -e '.[physics]'",
        )


class RenderUnavailableError(PluginError):
    """The physics world's camera cannot render offscreen with this ``MUJOCO_GL``."""

    def __init__(self, backend: str, reason: str) -> None:
        self.backend = backend
        self.reason = reason
        super().__init__(
            "world mujoco",
            f"its camera cannot render with MUJOCO_GL={backend!r} ({reason}); expected "
            "'egl' (Debian's libegl1) or 'osmesa' (libosmesa6) on a headless machine",
        )


class PhysicsDivergedError(BagbotError):
    """The simulation left the physical: NaN, Inf or a huge value, or MuJoCo dropped constraints.

    MuJoCo's own answer would be to reset the whole state to the model's
    initial one and go on (its auto-reset, switched off in this world), which
    would teleport the arm and the bag in the middle of a plan. The world
    raises instead; the step's execution is lost and the next one sets up anew.

    Attributes:
        problem: What MuJoCo found ("a bad velocity", "the contact buffer full", ...).
        index: MuJoCo's detail: the degree of freedom (a bad velocity or
            acceleration), the position coordinate (a bad position), the
            actuator (a bad command), or the count asked for.
        where: The body that coordinate moves, or "actuator <name>" ("" when
            it names none).
        index_of: What ``index`` counts ("degree of freedom", "position
            coordinate").
        time_s: Simulated time of the step, seconds.
        timestep_s: The physics step (``physics.timestep_s``), seconds.
    """

    #: Read by the set-up (``bagbot.run_parts.set_up_step``): a new set-up starts clean.
    set_up_again = True

    def __init__(
        self,
        problem: str,
        index: int,
        where: str,
        time_s: float,
        timestep_s: float,
        index_of: str = "degree of freedom",
    ) -> None:
        self.problem = problem
        self.index_of = index_of
        self.index = int(index)
        self.where = where
        self.time_s = float(time_s)
        self.timestep_s = float(timestep_s)
        if where.startswith("actuator "):
            at = f" at {where}"
        else:
            at = f" at {index_of} {index} ({where})" if where else ""
        super().__init__(
            f"the physics became unstable at t = {time_s:.3f} s: {problem}{at}; "
            "the state is not physical and was not kept (lower physics.timestep_s, "
            f"now {timestep_s:g} s, or the gains)"
        )
