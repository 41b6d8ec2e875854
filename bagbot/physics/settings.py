"""The ``[physics]`` settings of the physics world: one dataclass, the defaults in one place.

Each value is a documented choice (docs/physics-world.md, "The model" and
"Speed"). :class:`bagbot.config.RunConfig` holds one as ``config.physics``
(the run config's ``[physics]`` table); the ``mujoco`` world is built from it.
A value out of its range is a :class:`~plugins.errors.ConfigError` naming
``physics.<key>`` and the range.
"""

from __future__ import annotations

import dataclasses
import numbers
from collections.abc import Mapping
from typing import Any

from plugins.checks import (
    Section,
    check_choice,
    check_number,
    kept_absolute,
    number_problem,
    shown,
)
from plugins.errors import ConfigError

#: Range of every number: (low, high, integer). The one place they are decided.
BOUNDS: dict[str, tuple[float, float, bool]] = {
    "timestep_s": (0.0005, 0.01, False),
    "arm_kp": (1.0, 1e6, False),
    "arm_kv": (0.0, 1e5, False),
    "arm_armature": (0.0, 10.0, False),
    "arm_damping": (0.0, 1e4, False),
    "finger_kp": (1.0, 1e5, False),
    "finger_kv": (0.0, 1e4, False),
    "finger_force_n": (0.1, 1000.0, False),
    "finger_friction": (0.0, 10.0, False),
    "gripper_move_s": (0.01, 10.0, False),
    "cube_size_m": (0.01, 0.2, False),
    "cube_mass_kg": (0.001, 10.0, False),
    "cube_friction": (0.0, 10.0, False),
    "bag_width_m": (0.05, 1.0, False),  # or 0: the bag profile's
    "bag_length_m": (0.05, 1.0, False),
    "bag_opening_m": (0.02, 1.0, False),  # or 0: the bag profile's
    "bag_mass_kg": (0.001, 5.0, False),
    "cloth_radius_m": (0.0005, 0.02, False),
    "cloth_friction": (0.0, 10.0, False),
    "table_friction": (0.0, 10.0, False),
    "edge_damping": (0.0, 100.0, False),
    "bend_young_pa": (0.0, 1e10, False),
    "bend_thickness_m": (1e-5, 0.01, False),
    # applied explicitly: at 3 a vertex's drag time constant at 3 m/s is about
    # 23 ms, still twice the longest timestep_s
    "air_drag": (0.0, 3.0, False),
    "weld_pool": (1, 64, True),
    "weld_reach_m": (0.0, 0.1, False),
    "settle_s": (0.0, 10.0, False),
    "setup_sleep_s": (0.0, 30.0, False),
    "fold_levels": (1, 50, True),
    "mouth_lift_m": (0.0, 0.3, False),
    "mouth_pull_m": (0.0, 0.3, False),
    "solver_iterations": (1, 1000, True),
    "hold_noslip_iterations": (0, 1000, True),
    "sleep_tolerance": (0.0, 1.0, False),
}
#: Sizes that 0 leaves to the run's bag profile (:mod:`bagbot.physics.bag_size`).
PROFILE_SIZES = ("bag_width_m", "bag_opening_m")
#: The bag's (width, opening), m, when neither ``[physics]`` nor the profile gives
#: one: Bag 1 of Table 5.
DEFAULT_BAG_SIZE_M = (0.35, 0.30)
#: The switches (true / false).
SWITCHES = (
    "self_collision",
    "cloth_self_friction",
    "vertex_table_contact",
    "sleep",
    "reuse_setups",
)
#: MuJoCo's constraint solvers the world may use (PGS does not take the cloth).
SOLVERS = ("cg", "newton")
#: MuJoCo's integrators the world may use: bending elasticity needs "discrete".
INTEGRATORS = ("implicitfast", "discrete")
SOURCE = "physics settings"


@dataclasses.dataclass(frozen=True)
class PhysicsSettings(Section):
    """Physics parameters (SI units: s, m, kg, N, N m/rad), the run config's ``[physics]``.

    Attributes:
        timestep_s: MuJoCo's step (2 ms: the edge-constrained cloth is stable there);
            it must divide the driver's period (10 ms at the cell's 100 Hz).
        arm_kp: Position gain of each joint servo, N m/rad.
        arm_kv: Velocity gain of each joint servo (on the streamed velocity), N m s/rad.
        arm_armature: Reflected rotor inertia added to each joint, kg m^2.
        arm_damping: Viscous joint damping, N m s/rad.
        finger_kp, finger_kv: Finger servo gains, N/m and N s/m.
        finger_force_n: Squeeze force limit of each finger, N.
        finger_friction: Sliding friction of the fingertips.
        gripper_move_s: Time the world gives the fingers to open or close, s.
        cube_size_m, cube_mass_kg, cube_friction: The object (its friction is
            also its contact pair's with the table).
        bag_width_m, bag_length_m, bag_opening_m: The flat bag, m. Width and
            opening at 0 (the default) are the run's bag profile's (Table 5; Bag
            1: 0.35 and 0.30); a value given must be the profile's, within 1 cm.
        bag_grid: Vertices across the width and along the length of each panel.
        bag_mass_kg: Mass of the whole bag.
        cloth_radius_m: Collision radius (half the thickness) of the cloth.
        cloth_friction: Sliding friction of the cloth (on cloth, the cube and the
            fingertips take the larger of theirs and this).
        table_friction: Sliding friction of the table top. It decides every contact
            of the table but the cube's (MuJoCo's geom priority): cloth slides on
            it at 0.3 (a laminate top) and grips cloth at ``cloth_friction``, so a
            pinch of both layers drags the bag as one and a pinch of the top
            layer slides it over the bottom one (docs/physics-world.md).
        edge_damping: Damping of the edge constraints (``implicitfast`` only:
            MuJoCo's discrete integrator takes no edge damping).
        bend_young_pa, bend_thickness_m: The cloth's bending elasticity (MuJoCo's
            ``elastic2d="bend"``), a Young's modulus, Pa, over an elastic
            thickness, m; bending rigidity E t^3 / 12. 0: no bending stiffness
            (a limp cloth). Needs ``integrator = "discrete"``.
        air_drag: Drag coefficient of the cloth in still air (1.2 kg/m^3): each
            triangle is pushed against its velocity along its normal with
            ``0.5 rho air_drag area v_n |v_n|`` (a sheet falls flat-side
            slower than edge-on). 0: no air (MuJoCo's own fluid model acts on
            bodies' inertia boxes, which a cloth vertex has none of).
        integrator: MuJoCo's integrator, "implicitfast" or "discrete" (4.0's,
            which integrates flex elasticity; implicitfast no longer does).
        self_collision: Cloth-cloth contacts (the two panels and a fold).
        cloth_self_friction: Friction between cloth layers (``condim`` 3); off,
            cloth slides on cloth without friction (``condim`` 1: a third of the
            constraint rows of the panels' contacts). The table, the cube and the
            fingertips keep their friction on the cloth either way.
        vertex_table_contact: The table meets the cloth through one sphere per
            vertex instead of the flex's triangles (about 130 table contacts for the
            flat bag instead of 453; faster when awake, docs/physics-world.md
            "Speed"). Off by default: with it the top-layer SCRATCH+DRAG opened the
            mouth 3 of 6 times against 6 of 6 without (missing the rim twice).
        weld_pool: Most cloth vertices one grasp holds.
        weld_reach_m: A vertex is held when it touches a fingertip, or lies within
            this of the fingertips' centre and between their heights.
        settle_s: Simulated time the bag rests after each plan, and after a set-up
            made at its pose (step 2's, or any with ``reuse_setups`` off; a
            reused set-up was settled when it was made), s.
        setup_sleep_s: Longest further rest of the set-ups (steps 1, 3, 4), s, until
            MuJoCo puts the bag to sleep (with ``sleep``; 0: none). Asleep, the
            bag costs next to nothing until the arm brings something to it. A
            folded heap took 1.6-7.5 s, the opened bag 4.1 s.
        fold_levels: With ``reuse_setups``, step 1's fold line takes the nearest
            of this many lines evenly over the world's fold range (1: its
            middle), and each level's folded set-up is made once per run, the
            first time it is drawn.
        mouth_lift_m, mouth_pull_m: How high and how far inward the set-up of
            steps 3 and 4 lifts and lays back the top panel's rim, m.
        solver: MuJoCo's constraint solver, "newton" or "cg". CG steps the awake
            folded and held cloth 2-3 times as fast, but never converges in its 30
            iterations, so a settled bag never falls asleep (docs/physics-world.md,
            "Speed"): Newton is the default.
        solver_iterations: Most solver iterations per step (MuJoCo's default is
            100; a folded cloth's hundreds of contacts make each costly).
        hold_noslip_iterations: MuJoCo's noslip solver iterations while the
            fingers squeeze something other than cloth (closed, no weld, no
            finger on cloth: a held cube; ``CellSim.holding``): it takes out
            the creep that soft contacts let a squeezed object slip by, so a
            PICK holds through the raise and the transfer (docs/physics-world.md,
            "PICK+PLACE on a 2 cm table margin"); 0: off. Off otherwise: the
            weld holds cloth, and noslip over the cloth's many contacts would
            be costly and change how it slides.
        sleep: Let resting bodies sleep (MuJoCo's island sleeping) until touched.
        sleep_tolerance: Speed below which a body counts as resting, m/s.
        cell_config: A cell config TOML (the format ``bagbot calibrate`` and
            ``--cell`` use; its ``[cell]`` table or a file of cell keys) whose
            cell the world is built and planned on: the gripper (``"3f"``,
            ``"2f85"``), its mount, the table plane and margins. "" (the
            default): the default cell. A relative path is read from the
            current folder and kept absolute (the run directory records it so).
        reuse_setups: Make the folded bag of step 1 (once per fold level) and
            the opened bag of steps 3 and 4 once, centred, and turn and shift
            them to each episode's pose (true, the default; the table is flat
            and the same everywhere), instead of making each set-up again at
            every episode, with a fold line drawn over the whole range (false).
    """

    SECTION = "physics"
    timestep_s: float = 0.002
    arm_kp: float = 4000.0
    arm_kv: float = 120.0
    arm_armature: float = 0.1
    arm_damping: float = 1.0
    finger_kp: float = 400.0
    finger_kv: float = 10.0
    finger_force_n: float = 20.0
    finger_friction: float = 1.5
    gripper_move_s: float = 0.5
    cube_size_m: float = 0.05
    cube_mass_kg: float = 0.1
    cube_friction: float = 0.8
    bag_width_m: float = 0.0
    bag_length_m: float = 0.34
    bag_opening_m: float = 0.0
    bag_grid: tuple[int, int] = (9, 9)
    bag_mass_kg: float = 0.06
    cloth_radius_m: float = 0.004
    cloth_friction: float = 0.8
    table_friction: float = 0.3
    edge_damping: float = 0.05
    bend_young_pa: float = 0.0
    bend_thickness_m: float = 0.001
    air_drag: float = 0.0
    integrator: str = "implicitfast"
    self_collision: bool = True
    cloth_self_friction: bool = True
    vertex_table_contact: bool = False
    weld_pool: int = 12
    weld_reach_m: float = 0.02
    settle_s: float = 0.5
    setup_sleep_s: float = 10.0
    fold_levels: int = 3
    mouth_lift_m: float = 0.08
    mouth_pull_m: float = 0.05
    solver: str = "newton"
    solver_iterations: int = 30
    hold_noslip_iterations: int = 20
    sleep: bool = True
    sleep_tolerance: float = 0.001
    cell_config: str = ""
    reuse_setups: bool = True

    def __post_init__(self) -> None:
        if not isinstance(self.cell_config, str):
            raise ConfigError(
                SOURCE,
                f"{self.cell_config!r} is not a path (a string)",
                key="physics.cell_config",
            )
        if self.cell_config:
            # read from the folder the run starts in and kept absolute, so a
            # resume or evaluate from another folder reads the same file
            object.__setattr__(self, "cell_config", kept_absolute(self.cell_config))
        for name, (low, high, integer) in BOUNDS.items():
            value = getattr(self, name)
            if name in PROFILE_SIZES:
                zero = isinstance(value, numbers.Real) and not isinstance(value, bool)
                if zero and value == 0:
                    continue  # the bag profile's
                problem = number_problem(value, low, high, integer)
                if problem:
                    raise ConfigError(
                        SOURCE,
                        f"{value!r} is not {problem}, nor 0 (the bag profile's)",
                        key=f"physics.{name}",
                    )
            check_number(SOURCE, f"physics.{name}", value, low, high, integer)
        for name in SWITCHES:
            if not isinstance(getattr(self, name), bool):
                raise ConfigError(
                    SOURCE,
                    f"{getattr(self, name)!r} is not true/false",
                    key=f"physics.{name}",
                )
        check_choice(SOURCE, "physics.solver", self.solver, SOLVERS)
        check_choice(SOURCE, "physics.integrator", self.integrator, INTEGRATORS)
        if self.bend_young_pa > 0 and self.integrator != "discrete":
            raise ConfigError(
                SOURCE,
                f'{self.bend_young_pa!r} needs integrator = "discrete" (MuJoCo '
                f"integrates flex elasticity only there), not {self.integrator!r}",
                key="physics.bend_young_pa",
            )
        grid = self.bag_grid
        if (
            not isinstance(grid, tuple | list)
            or len(grid) != 2
            or not all(
                isinstance(v, int) and not isinstance(v, bool) and 4 <= v <= 40
                for v in grid
            )
        ):
            raise ConfigError(
                SOURCE,
                f"{shown(grid)} is not two integers in [4, 40] (vertices across, along)",
                key="physics.bag_grid",
            )
        object.__setattr__(self, "bag_grid", (int(grid[0]), int(grid[1])))
        if 0 < self.bag_width_m < self.bag_opening_m:
            raise ConfigError(
                SOURCE,
                f"{self.bag_opening_m!r} is wider than the bag ({self.bag_width_m!r} m)",
                key="physics.bag_opening_m",
            )

    @classmethod
    def from_dict(cls, data: Any, source: str = "[physics]") -> PhysicsSettings:
        """From a TOML table (None: the defaults); see :meth:`Section.from_mapping`."""
        if data is None:
            return cls()
        if not isinstance(data, Mapping):
            raise ConfigError(source, f"expected a table, got {type(data).__name__}")
        return cls.from_mapping(data, source)


def check_driver_period(settings: PhysicsSettings, driver_rate_hz: float) -> None:
    """ConfigError naming physics.timestep_s unless it divides the driver's period.

    The driver holds each set point for whole physics steps; a step that does
    not divide 1 / ``driver_rate_hz`` would hold it longer or shorter than the
    plan's timing (3 ms steps at 100 Hz: 9 ms a set point, the arm 10 % behind).
    """
    period = 1.0 / float(driver_rate_hz)
    steps = period / settings.timestep_s
    if abs(steps - round(steps)) > 1e-6 * max(1.0, steps):
        low, high = BOUNDS["timestep_s"][:2]
        whole = [period / n for n in range(1, 200) if low <= period / n <= high]
        # the divisors a person would write (0.0025, not 0.00333333...)
        tidy = [t for t in whole if f"{t:.4g}" == f"{t:.12g}"]
        tidy = [
            f"{t:g}"
            for t in sorted(tidy, key=lambda t: abs(t - settings.timestep_s))[:4]
        ]
        hint = f"e.g. {', '.join(tidy)}" if tidy else "the period over a whole number"
        held = max(1, round(steps))
        raise ConfigError(
            SOURCE,
            f"{shown(settings.timestep_s)} s does not divide the driver's period "
            f"{period:g} s (the cell's driver_rate_hz = {driver_rate_hz:g}): each set "
            f"point would be held {held} step{'s' if held > 1 else ''} "
            f"({held * settings.timestep_s:g} s), not the plan's "
            f"{period:g} s; expected a step that divides it ({hint})",
            key="physics.timestep_s",
        )
