"""The running simulation: MuJoCo model and data of the cell, and named access to its parts.

:class:`CellSim` compiles :func:`bagbot.physics.scene.build_xml`, keeps the
indices the driver, the grasp weld, the contact monitor and the camera need,
and steps the physics with the arm servo's set points held (a zero-order hold
between driver samples, as a robot controller holds its last command).
"""

from __future__ import annotations

import logging
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from bagbot.physics import ensure_gl_backend
from bagbot.physics.bag import BagMesh, bag_mesh
from bagbot.physics.bag_size import sized_for_bag
from bagbot.physics.errors import PhysicsDivergedError
from bagbot.physics.scene import FINGER_HITS_WELDED, ROBOT_HITS, VERTEX_BIT, build_xml
from bagbot.physics.settings import PhysicsSettings
from motion.cell import Cell
from motion.model import JOINT_NAMES
from perception.geometry import CameraModel

log = logging.getLogger(__name__)

#: Radius of the green label discs, metres (as the sim world draws them).
LABEL_RADIUS_M = 0.01
#: Geom group of the arm and gripper (left out of camera frames).
ARM_GROUP = 3
#: Geom group of the cloth's vertex spheres (never drawn: the flex is the cloth).
VERTEX_GROUP = 4
#: Density of still air, kg/m^3 (the cloth's drag, :attr:`PhysicsSettings.air_drag`).
AIR_DENSITY_KG_M3 = 1.2
#: Vertices slower than this, m/s, take no drag: MuJoCo keeps a body with an applied
#: force awake, and at 1 cm/s the drag is 2.4e-5 of a vertex's weight at ``air_drag`` 1.
DRAG_MIN_SPEED_M_S = 0.01
#: MuJoCo's warnings after which the state is not physics any more: a NaN, Inf or
#: huge value (its lastinfo the degree of freedom), or constraints dropped for
#: want of memory (the cloth would fall through what it no longer touches).
UNSTABLE = {
    "mjWARN_BADCTRL": "a bad actuator command (NaN, Inf or huge)",
    "mjWARN_BADQPOS": "a bad position (NaN, Inf or huge)",
    "mjWARN_BADQVEL": "a bad velocity (NaN, Inf or huge)",
    "mjWARN_BADQACC": "a bad acceleration (NaN, Inf or huge)",
    "mjWARN_CONTACTFULL": "the contact buffer full (contacts dropped)",
    "mjWARN_CNSTRFULL": "the constraint buffer full (constraints dropped)",
}


def _log_mujoco_warning(message: str) -> None:
    """MuJoCo's warnings go to this module's logger, not to a file in the working folder."""
    log.warning("MuJoCo: %s", message.strip())


@dataclass(frozen=True)
class GeomSets:
    """Geom ids by role: the table, arm links, gripper palm, fingertips, other finger parts."""

    table: int
    arm: frozenset[int]
    palm: frozenset[int]
    fingertips: frozenset[int]
    finger: frozenset[int]
    cube: int


class CellSim:
    """The compiled cell (see module docstring)."""

    def __init__(
        self,
        cell: Cell,
        camera: CameraModel,
        settings: PhysicsSettings | None = None,
        with_bag: bool = True,
        bag_origin_m: tuple[float, float, float] | None = None,
    ) -> None:
        ensure_gl_backend()
        import mujoco

        # MuJoCo's own handler prints and appends to MUJOCO_LOG.TXT in the
        # working folder; the project logs instead (and raises, see step)
        mujoco.set_mju_user_warning(_log_mujoco_warning)
        self.mujoco = mujoco
        self.cell = cell
        self.camera = camera
        # sizes left to a profile and no profile here: Bag 1's
        self.settings = sized_for_bag(settings or PhysicsSettings(), None)
        s = self.settings
        self.bag: BagMesh | None = (
            bag_mesh(
                s.bag_width_m,
                s.bag_length_m,
                s.bag_opening_m,
                *s.bag_grid,
                radius_m=s.cloth_radius_m,
            )
            if with_bag
            else None
        )
        origin = bag_origin_m or (0.55, 0.0, cell.table_z_m)
        self.xml = build_xml(cell, camera, s, self.bag, origin)
        spec = mujoco.MjSpec.from_string(self.xml)
        if self.bag is not None:
            for i in self.bag.labels:  # green discs sewn on the mouth's rim
                spec.body(f"bag_{int(i)}").add_geom(
                    name=f"label_{int(i)}",
                    type=mujoco.mjtGeom.mjGEOM_CYLINDER,
                    size=[LABEL_RADIUS_M, 0.0005, 0.0],
                    pos=[0.0, 0.0, s.cloth_radius_m + 0.0006],
                    rgba=[0.5, 1.0, 0.0, 1.0],
                    contype=0,
                    conaffinity=0,
                    density=0.0,
                )
            # the cloth meets the table through one sphere per vertex: a
            # triangle on the table gave 3 contacts, so each vertex had ~6
            for i in range(len(self.bag.points_m)) if s.vertex_table_contact else ():
                spec.body(f"bag_{i}").add_geom(
                    name=f"bag_vertex_{i}",
                    type=mujoco.mjtGeom.mjGEOM_SPHERE,
                    size=[s.cloth_radius_m, 0.0, 0.0],
                    contype=int(VERTEX_BIT),
                    conaffinity=0,
                    condim=3,
                    friction=[s.cloth_friction, 0.005, 0.0001],
                    density=0.0,
                    group=VERTEX_GROUP,
                    rgba=[1.0, 1.0, 1.0, 0.0],
                )
        self.model = spec.compile()
        self.data = mujoco.MjData(self.model)
        m = self.model
        self.arm_qpos = np.array([m.joint(n).qposadr[0] for n in JOINT_NAMES])
        self.arm_dof = np.array([m.joint(n).dofadr[0] for n in JOINT_NAMES])
        self.pos_act = np.array([m.actuator(f"{n}_pos").id for n in JOINT_NAMES])
        self.vel_act = np.array([m.actuator(f"{n}_vel").id for n in JOINT_NAMES])
        names = [m.actuator(i).name for i in range(m.nu)]
        self.finger_act = np.array(
            [i for i, n in enumerate(names) if n.startswith("finger_")], dtype=int
        )
        self.finger_travel_m = m.actuator_ctrlrange[self.finger_act, 1].copy()
        self.tcp_site = m.site("tcp").id
        self.gripper_body = m.body("gripper").id
        arm, palm, tips, finger = set(), set(), set(), set()
        for g in range(m.ngeom):
            name = m.geom(g).name
            body = m.body(m.geom_bodyid[g]).name
            if body.startswith("lbr_link"):
                arm.add(g)
            elif body == "gripper":
                palm.add(g)
            elif body.startswith("finger_"):
                (tips if name.startswith("fingertip") else finger).add(g)
        for g in arm | palm | tips | finger:
            m.geom_group[g] = ARM_GROUP
        self.geoms = GeomSets(
            table=m.geom("table").id,
            arm=frozenset(arm),
            palm=frozenset(palm),
            fingertips=frozenset(tips),
            finger=frozenset(finger),
            cube=m.geom("cube").id,
        )
        self.cube_body = m.body("cube").id
        #: (G,) the fingers' and fingertips' geoms (what squeezes)
        self._hand_geoms = np.array(sorted(self.geoms.fingertips | self.geoms.finger))
        self.cube_qpos = m.joint("cube_free").qposadr[0]
        if self.bag is not None:
            self.bag_bodies = np.array(
                [m.body(f"bag_{i}").id for i in range(len(self.bag.points_m))]
            )
            self.weld_ids = np.array(
                [m.equality(f"grasp_weld_{k}").id for k in range(s.weld_pool)]
            )
            first = m.body("bag_0")
            self.bag_qpos0 = int(m.jnt_qposadr[first.jntadr[0]])
            self.bag_dof0 = int(m.jnt_dofadr[first.jntadr[0]])
            # every vertex is a body of its own: a tree each (MuJoCo's islands
            # put the cloth's trees to sleep together)
            self.bag_trees = np.unique(m.body_treeid[self.bag_bodies])
            # (V, T) a third of each triangle's force to each of its corners
            tri = self.bag.triangles
            self._corner_share = np.zeros((len(self.bag.points_m), len(tri)))
            for corner in range(3):
                self._corner_share[tri[:, corner], np.arange(len(tri))] += 1.0 / 3.0
            self.flex_id = 0  # the only flex
            self.label_geoms = np.array(
                [m.geom(f"label_{int(i)}").id for i in self.bag.labels]
            )
            self.hand_body = m.body("setup_hand").id
            self.hand_mocap = int(m.body_mocapid[self.hand_body])
        self._unstable_codes = np.array(
            [int(getattr(mujoco.mjtWarning, name)) for name in UNSTABLE]
        )
        self.qpos0 = self.data.qpos.copy()
        self.time_s = 0.0
        self.steps = 0

    # ------------------------------------------------------------ arm
    def arm_q(self) -> NDArray[np.float64]:
        """(7,) simulated joint positions, rad."""
        return self.data.qpos[self.arm_qpos].copy()

    def arm_qd(self) -> NDArray[np.float64]:
        """(7,) simulated joint velocities, rad/s."""
        return self.data.qvel[self.arm_dof].copy()

    def set_arm(self, q: NDArray[np.float64]) -> None:
        """Put the arm at ``q`` (7,) rad at rest, the servo holding it there."""
        self.data.qpos[self.arm_qpos] = q
        self.data.qvel[self.arm_dof] = 0.0
        self.command(q, np.zeros(7))
        self.forward()

    def command(self, q: NDArray[np.float64], qd: NDArray[np.float64]) -> None:
        """Set the servo's position (7,) rad and velocity (7,) rad/s set points."""
        self.data.ctrl[self.pos_act] = q
        self.data.ctrl[self.vel_act] = qd

    def set_fingers(self, opening: float) -> None:
        """Finger set point: 1 fully open .. 0 fully closed."""
        self.data.ctrl[self.finger_act] = (1.0 - opening) * self.finger_travel_m

    def holding(self) -> bool:
        """Whether the fingers squeeze something other than cloth: closed, no weld, no cloth touched.

        The squeeze of the cube (or of air); a grasp of cloth, welded or not
        yet, is not one (the weld holds cloth, and noslip over the cloth's
        contacts would cost a lot and change how it slides).
        """
        d = self.data
        if not (d.ctrl[self.finger_act] > 0.0).any():
            return False
        if self.bag is None:
            return True
        if d.eq_active[self.weld_ids].any():
            return False
        n = d.ncon
        on_cloth = np.isin(d.contact.geom[:n], self._hand_geoms).any(axis=1) & (
            d.contact.flex[:n] == self.flex_id
        ).any(axis=1)
        return not bool(on_cloth.any())

    def finger_closure(self) -> NDArray[np.float64]:
        """(F,) finger slide positions as a fraction of their travel (0 open)."""
        m = self.model
        joints = m.actuator_trnid[self.finger_act, 0]
        return self.data.qpos[m.jnt_qposadr[joints]] / self.finger_travel_m

    def tcp_m(self) -> NDArray[np.float64]:
        """(3,) TCP position from the simulated joints, base frame, metres."""
        return self.data.site_xpos[self.tcp_site].copy()

    # ------------------------------------------------------------ time
    def step(self, n: int = 1) -> None:
        """Advance ``n`` physics steps (the cloth's air drag and the hold's noslip set before each).

        Raises PhysicsDivergedError when MuJoCo found the state unstable (NaN,
        Inf or a huge value) or dropped constraints for want of memory; the
        state stays broken until :meth:`reset`.
        """
        drag = self.bag is not None and self.settings.air_drag > 0.0
        hold = self.settings.hold_noslip_iterations
        counts, codes = self.data.warning.number, self._unstable_codes
        try:
            for _ in range(int(n)):
                if drag:
                    self._air_drag()
                if hold:  # only a squeezed, unwelded hold needs it (and pays for it)
                    self.model.opt.noslip_iterations = hold if self.holding() else 0
                self.mujoco.mj_step(self.model, self.data)
                self.steps += 1
                if counts[codes].any():  # each step: the first bad one is named
                    self._raise_unstable()
        finally:
            self.time_s = float(self.data.time)

    def _raise_unstable(self) -> None:
        """PhysicsDivergedError for the warning of :data:`UNSTABLE` MuJoCo raised."""
        self.time_s = float(self.data.time)
        for name, problem in UNSTABLE.items():
            stat = self.data.warning[int(getattr(self.mujoco.mjtWarning, name))]
            if stat.number:
                index, index_of = int(stat.lastinfo), "degree of freedom"
                if name.endswith("FULL"):
                    where = ""
                elif name == "mjWARN_BADCTRL":  # its index is the actuator's
                    where = f"actuator {self.model.actuator(index).name}"
                elif name == "mjWARN_BADQPOS":  # its index is qpos's, not a dof's
                    where, index_of = self._qpos_body(index), "position coordinate"
                else:
                    where = self._dof_body(index)
                raise PhysicsDivergedError(
                    problem,
                    index,
                    where,
                    self.time_s,
                    float(self.model.opt.timestep),
                    index_of,
                )

    def _qpos_body(self, coordinate: int) -> str:
        """The name of the body position coordinate ``coordinate`` moves ("" when out of range).

        A free joint has 7 coordinates and 6 degrees of freedom, so qpos and
        qvel indices differ after the cube's.
        """
        m = self.model
        if not 0 <= coordinate < m.nq:
            return ""
        joint = int(np.searchsorted(m.jnt_qposadr, coordinate, side="right")) - 1
        body = m.body(int(m.jnt_bodyid[joint]))
        return body.name or f"body {body.id}"

    def _dof_body(self, dof: int) -> str:
        """The name of the body that degree of freedom ``dof`` moves ("" when out of range)."""
        m = self.model
        if not 0 <= dof < m.nv:
            return ""
        body = m.body(int(m.dof_bodyid[dof]))
        return body.name or f"body {body.id}"

    def steps_for(self, seconds: float) -> int:
        """Physics steps covering ``seconds`` of simulated time (at least 1)."""
        return max(1, round(seconds / self.model.opt.timestep))

    def _air_drag(self) -> None:
        """Put the cloth's air drag into ``qfrc_applied`` for the next step.

        Per triangle ``F = -0.5 rho C_d A v_n |v_n| n`` (``v_n`` its mean
        vertex velocity along its unit normal ``n``), a third on each corner.
        With the cross product ``c`` of two edges (``|c| = 2 A``) that is
        ``-0.25 rho C_d (v.c)|v.c| c / |c|^2``. The velocities are current;
        the normals and areas come from the positions of the step before (one
        2 ms step, against drag's time constant of about 70 ms per vertex at
        3 m/s). A vertex slower than :data:`DRAG_MIN_SPEED_M_S` takes no share
        of its triangles' force, so a triangle with a resting corner is braked
        by two thirds of the formula.
        """
        mesh = self.bag
        assert mesh is not None
        d = self.data
        a = self.bag_dof0
        n = 3 * len(self.bag_bodies)
        v = d.qvel[a : a + n].reshape(-1, 3)
        moving = np.einsum("ij,ij->i", v, v) > DRAG_MIN_SPEED_M_S**2
        if not moving.any():  # at rest (or asleep): no drag, nothing kept awake
            d.qfrc_applied[a : a + n] = 0.0
            return
        p = d.xpos[self.bag_bodies]
        tri = mesh.triangles
        c = np.cross(p[tri[:, 1]] - p[tri[:, 0]], p[tri[:, 2]] - p[tri[:, 0]])
        vc = np.einsum("ij,ij->i", v[tri].mean(axis=1), c)
        c2 = np.maximum(np.einsum("ij,ij->i", c, c), 1e-18)
        k = -0.25 * AIR_DENSITY_KG_M3 * self.settings.air_drag
        f = (k * vc * np.abs(vc) / c2)[:, None] * c  # (T, 3) N
        force = self._corner_share @ f
        force[~moving] = 0.0
        d.qfrc_applied[a : a + n] = force.ravel()

    # ------------------------------------------------------------ bag
    def bag_positions(self) -> NDArray[np.float64]:
        """(V, 3) cloth vertex positions, base frame, metres."""
        return self.data.xpos[self.bag_bodies].copy()

    def set_bag_offsets(
        self,
        offsets_m: NDArray[np.float64],
        velocities_m_s: NDArray[np.float64] | None = None,
    ) -> None:
        """Place the cloth at rest shape + ``offsets_m`` (V, 3), m; at rest, or moving at ``velocities_m_s`` (V, 3)."""
        self.wake()
        n = len(self.bag_bodies)
        a = self.bag_qpos0
        self.data.qpos[a : a + 3 * n] = np.asarray(offsets_m, dtype=float).ravel()
        v = self.bag_dof0
        self.data.qvel[v : v + 3 * n] = (
            0.0
            if velocities_m_s is None
            else np.asarray(velocities_m_s, dtype=float).ravel()
        )
        self.forward()

    def bag_velocities(self) -> NDArray[np.float64]:
        """(V, 3) cloth vertex velocities, base frame, m/s."""
        v = self.bag_dof0
        return self.data.qvel[v : v + 3 * len(self.bag_bodies)].reshape(-1, 3).copy()

    def bag_asleep(self) -> bool:
        """Whether MuJoCo has put the cloth to sleep (False without a bag or with sleep off)."""
        if self.bag is None or not self.settings.sleep:
            return False
        return not bool(self.data.tree_awake[self.bag_trees].any())

    def zero_bag_velocities(self) -> None:
        """Set every cloth vertex's velocity to 0 (a bag MuJoCo found at rest)."""
        v = self.bag_dof0
        self.data.qvel[v : v + 3 * len(self.bag_bodies)] = 0.0

    def forward(self) -> None:
        """Recompute every derived quantity, sleeping bodies' included.

        MuJoCo skips sleeping bodies in ``mj_forward``: a position written into
        ``qpos`` would leave their geoms (what collides and renders) behind.
        """
        m = self.model
        flags = m.opt.enableflags
        m.opt.enableflags = flags & ~int(self.mujoco.mjtEnableBit.mjENBL_SLEEP)
        try:
            self.mujoco.mj_forward(m, self.data)
        finally:
            m.opt.enableflags = flags

    def wake(self) -> None:
        """Wake every sleeping body (a released cloth must fall, not hang asleep)."""
        if not self.model.ntree:
            return
        self.data.tree_asleep[:] = -self.mujoco.mjMINAWAKE
        self.forward()

    def finger_cloth_contacts(self, on: bool) -> None:
        """Switch the fingers' contacts with the cloth on or off (table and cube stay)."""
        if self.bag is None:
            return
        fingers = np.array(sorted(self.geoms.fingertips | self.geoms.finger))
        self.model.geom_conaffinity[fingers] = (
            int(ROBOT_HITS) if on else FINGER_HITS_WELDED
        )

    def cube_in_hand(self) -> bool:
        """Whether the arm or gripper (links, palm, fingers) touches the cube (the last step's contacts)."""
        d, g = self.data, self.geoms
        hand = np.fromiter(g.fingertips | g.finger | g.palm | g.arm, dtype=int)
        # a folded cloth makes ~1 400 contacts: compare them as arrays
        g1, g2 = d.contact.geom1[: d.ncon], d.contact.geom2[: d.ncon]
        with_cube = ((g1 == g.cube) & np.isin(g2, hand)) | (
            (g2 == g.cube) & np.isin(g1, hand)
        )
        return bool(with_cube.any())

    def cube_position(self) -> NDArray[np.float64]:
        """(3,) cube centre, base frame, metres."""
        return self.data.xpos[self.cube_body].copy()

    def cube_quaternion(self) -> NDArray[np.float64]:
        """(4,) the cube's orientation, unit quaternion (w, x, y, z), base frame."""
        a = self.cube_qpos
        return self.data.qpos[a + 3 : a + 7].copy()

    def set_cube(
        self,
        xyz_m: Sequence[float],
        quaternion_wxyz: Sequence[float] = (1.0, 0.0, 0.0, 0.0),
    ) -> None:
        """Put the cube at ``xyz_m``, m, turned by ``quaternion_wxyz`` (default upright), at rest."""
        self.wake()  # a sleeping body ignores a new position
        a = self.cube_qpos
        self.data.qpos[a : a + 3] = xyz_m
        self.data.qpos[a + 3 : a + 7] = quaternion_wxyz
        dof = self.model.jnt_dofadr[self.model.body_jntadr[self.cube_body]]
        self.data.qvel[dof : dof + 6] = 0.0
        self.forward()

    def reset(self) -> None:
        """Back to the compiled initial state."""
        self.mujoco.mj_resetData(self.model, self.data)
        self.data.eq_active[:] = self.model.eq_active0
        self.forward()
