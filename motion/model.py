"""The kinematic model of the iiwa 14 with its gripper, on Pinocchio.

Built from the arm's data files (``motion.robot_data``: the bundled URDF, its
collision spheres, the limits TOML) and the gripper the cell names
(``motion.grippers``), whose spheres sit on the flange link; those named
``fingertip*`` are the fingertip spheres.

The TCP sits ``cell.tcp_offset_m`` past the flange along the flange z axis (by
default the gripper's fingertip centre); spheres of a ``tcp`` link, if a URDF
has any, move with it. Everything is in the base frame, metres and radians.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from motion.cell import Cell, load_cell
from motion.grippers import FLANGE_LINK, SphereSpec
from motion.robot_data import (
    JOINT_NAMES,
    N_JOINTS,
    collision_spheres,
    load_joint_data,
    urdf_path,
)
from plugins.errors import ConfigError, InvalidValueError

log = logging.getLogger(__name__)

#: Link whose spheres are given in the TCP frame (they follow the TCP offset);
#: the gripper sits on ``FLANGE_LINK`` (motion.grippers), the flange, with no offset.
TCP_LINK = "tcp"
#: Frame name of the TCP the model adds with the cell's offset.
TCP_FRAME = "bagbot_tcp"


@dataclass
class Kinematics:
    """Everything one control tick needs, from one FK pass.

    Attributes:
        tcp_pose: (4, 4) TCP pose in the base frame (metres).
        tcp_jacobian: (6, 7) TCP Jacobian, LOCAL_WORLD_ALIGNED ([v; omega]).
        sphere_centers_m: (S, 3) sphere centres, base frame.
        sphere_jz: (S, 7) d(z of each centre)/dq, metres per radian.
    """

    tcp_pose: NDArray[np.float64]
    tcp_jacobian: NDArray[np.float64]
    sphere_centers_m: NDArray[np.float64]
    sphere_jz: NDArray[np.float64]


class RobotModel:
    """The iiwa 14 with gripper: Pinocchio model and data plus the collision spheres.

    ``urdf_path`` is the URDF the model was built from; the plan check and the
    placo backend rebuild their own models from that same file, so a plan is
    judged on the robot it was planned with.
    """

    def __init__(
        self,
        model: pin.Model,
        cell: Cell,
        spheres: tuple[SphereSpec, ...],
        a_max: NDArray[np.float64],
        home_q: NDArray[np.float64],
        urdf: str | Path | None = None,
    ) -> None:
        self.model = model
        self.urdf_path = Path(urdf) if urdf is not None else urdf_path()
        self.cell = cell
        self.n_joints = N_JOINTS
        self.joint_names = JOINT_NAMES
        self.q_min = np.array(model.lowerPositionLimit, dtype=float)
        self.q_max = np.array(model.upperPositionLimit, dtype=float)
        self.v_max = np.array(model.velocityLimit, dtype=float)
        self.effort_max = np.array(model.effortLimit, dtype=float)
        self.a_max = np.asarray(a_max, dtype=float)
        self.home_q = np.asarray(home_q, dtype=float)
        self.spheres = spheres
        self.sphere_names = tuple(s.name for s in spheres)
        self.sphere_radii = np.array([s.radius_m for s in spheres], dtype=float)
        self.sphere_is_finger = np.array([s.is_finger for s in spheres], dtype=bool)
        self.tcp_offset_m = cell.tcp_offset_m
        self.gripper = cell.gripper

        flange_id = model.getFrameId(FLANGE_LINK)
        flange = model.frames[flange_id]
        self.tcp_in_joint = flange.placement * pin.SE3(
            np.eye(3), np.array([0.0, 0.0, cell.tcp_offset_m])
        )
        self.tcp_frame_id = model.addFrame(
            pin.Frame(
                TCP_FRAME,
                flange.parentJoint,
                flange_id,
                self.tcp_in_joint,
                pin.FrameType.OP_FRAME,
            )
        )
        self.data = model.createData()

        # Each sphere as (parent joint, centre in that joint's frame); the fast
        # path below needs only joint placements and the world-frame joint Jacobian.
        parents, local = [], []
        for s in spheres:
            if s.link == TCP_LINK:
                base = self.tcp_in_joint
                parent = flange.parentJoint
            else:
                if not model.existFrame(s.link):
                    raise ConfigError(
                        "urdf", f"sphere {s.name} on unknown link", s.link
                    )
                fr = model.frames[model.getFrameId(s.link)]
                base, parent = fr.placement, fr.parentJoint
            parents.append(parent)
            local.append(base.act(np.asarray(s.offset_m, dtype=float)))
        self._sphere_parent = np.array(parents, dtype=int)
        self._sphere_local_h = np.hstack(
            [np.array(local), np.ones((len(local), 1))]
        )  # (S, 4)
        self._joint_ids = sorted(set(parents))
        self._parent_slot = np.array([self._joint_ids.index(p) for p in parents])
        # column k of the Jacobian moves a point on joint j iff k < j (serial chain)
        self._sphere_mask = (
            np.arange(N_JOINTS)[None, :] < self._sphere_parent[:, None]
        ).astype(float)
        self.finger_index = np.flatnonzero(self.sphere_is_finger)
        self._tcp_joint = flange.parentJoint
        # reach: shoulder (A2), elbow (A4) and wrist (A6) centres are fixed on the
        # chain, so the wrist can be at most upper arm + forearm from the shoulder
        o = self.joint_origins(np.zeros(N_JOINTS))
        flange_at_zero = self.flange_pose(np.zeros(N_JOINTS))[:3, 3]
        self.shoulder_m = o[1].copy()
        self.arm_reach_m = float(
            np.linalg.norm(o[3] - o[1]) + np.linalg.norm(o[5] - o[3])
        )
        self.wrist_to_tcp_m = float(
            np.linalg.norm(flange_at_zero - o[5]) + cell.tcp_offset_m
        )
        self._prepare_fast_path()

    @classmethod
    def load(
        cls, cell: Cell | None = None, urdf: str | Path | None = None
    ) -> RobotModel:
        """Load the bundled URDF (or ``urdf``) with the cell's gripper and TCP offset."""
        cell = cell if cell is not None else load_cell()
        path = Path(urdf) if urdf is not None else urdf_path()
        model = pin.buildModelFromUrdf(str(path))
        names = tuple(model.names[i] for i in range(1, model.njoints))
        if names != JOINT_NAMES:
            raise ConfigError(str(path), f"joints {names}, expected {JOINT_NAMES}")
        a_max, home_q = load_joint_data()
        if cell.home_q_rad is not None:  # the cell's own waiting pose
            home_q = np.asarray(cell.home_q_rad, dtype=float)
        robot = cls(
            model, cell, collision_spheres(cell, path), a_max, home_q, urdf=path
        )
        if cell.home_q_rad is not None:
            robot.check_home()
        return robot

    def check_home(self) -> None:
        """InvalidValueError naming ``home_q_rad`` when the home is outside the limits, box or near the table.

        Every plan starts and ends at the home, so it must pass what the plan
        check asks of any configuration: inside the joint limits minus the
        guard band, the TCP inside the workspace box, every sphere above the
        table plus its margin.
        """
        q, band = self.home_q, self.cell.guard_band_rad
        lo, hi = self.q_min + band, self.q_max - band
        out = [
            f"{name} {v:.4f} not in [{a:.4f}, {b:.4f}]"
            for name, v, a, b in zip(self.joint_names, q, lo, hi, strict=True)
            if not a <= v <= b
        ]
        if out:
            raise InvalidValueError(
                "home_q_rad",
                q.tolist(),
                f"joint positions inside the limits minus the guard band "
                f"({band} rad): {'; '.join(out)}",
            )
        tcp = self.tcp_position(q)
        if not self.cell.in_workspace(tcp):
            raise InvalidValueError(
                "home_q_rad",
                q.tolist(),
                f"a TCP inside the workspace box {list(self.cell.workspace_min_m)} .. "
                f"{list(self.cell.workspace_max_m)} m; it is at "
                f"{[round(float(v), 4) for v in tcp]} m",
            )
        clear = self.clearances(q)
        low = [
            f"{self.sphere_names[i]} {clear[i] * 100:.1f} cm"
            for i in np.flatnonzero(clear < 0.0)
        ]
        if low:
            raise InvalidValueError(
                "home_q_rad",
                q.tolist(),
                f"every sphere above the table plus table_margin_m="
                f"{self.cell.table_margin_m} m; below it: {', '.join(low)}",
            )

    # -- single quantities -------------------------------------------------
    def check_q(self, q: NDArray) -> NDArray[np.float64]:
        """``q`` as a finite (7,) float array, else InvalidValueError."""
        qa = np.asarray(q, dtype=float)
        if qa.shape != (N_JOINTS,) or not np.all(np.isfinite(qa)):
            raise InvalidValueError("q", q, "7 finite joint positions in radians")
        return qa

    def fk(self, q: NDArray) -> None:
        """Update the joint and frame placements of ``self.data`` for ``q``."""
        pin.forwardKinematics(self.model, self.data, self.check_q(q))
        pin.updateFramePlacements(self.model, self.data)

    def tcp_pose(self, q: NDArray) -> NDArray[np.float64]:
        """(4, 4) TCP pose in the base frame for ``q`` (metres)."""
        pin.forwardKinematics(self.model, self.data, self.check_q(q))
        return pin.updateFramePlacement(
            self.model, self.data, self.tcp_frame_id
        ).homogeneous

    def tcp_position(self, q: NDArray) -> NDArray[np.float64]:
        """(3,) TCP position in the base frame, metres."""
        return self.tcp_pose(q)[:3, 3].copy()

    def flange_pose(self, q: NDArray) -> NDArray[np.float64]:
        """(4, 4) flange pose in the base frame."""
        pin.forwardKinematics(self.model, self.data, self.check_q(q))
        fid = self.model.getFrameId(FLANGE_LINK)
        return pin.updateFramePlacement(self.model, self.data, fid).homogeneous

    def joint_origins(self, q: NDArray) -> NDArray[np.float64]:
        """(7, 3) origins of the joint frames A1..A7 in the base frame, metres."""
        pin.forwardKinematics(self.model, self.data, self.check_q(q))
        return np.array([self.data.oMi[j].translation for j in range(1, N_JOINTS + 1)])

    def sphere_centers(self, q: NDArray) -> NDArray[np.float64]:
        """(S, 3) centres of the collision spheres, base frame, metres."""
        pin.forwardKinematics(self.model, self.data, self.check_q(q))
        return self._centers()

    def fingertip_positions(self, q: NDArray) -> NDArray[np.float64]:
        """(F, 3) centres of the fingertip spheres, base frame, metres."""
        return self.sphere_centers(q)[self.finger_index]

    def tcp_jacobian(self, q: NDArray) -> NDArray[np.float64]:
        """(6, 7) TCP Jacobian [linear; angular], LOCAL_WORLD_ALIGNED."""
        pin.computeJointJacobians(self.model, self.data, self.check_q(q))
        return pin.getFrameJacobian(
            self.model, self.data, self.tcp_frame_id, pin.LOCAL_WORLD_ALIGNED
        )

    def sphere_jacobians_z(self, q: NDArray) -> NDArray[np.float64]:
        """(S, 7) z rows of each sphere centre's world-aligned translational Jacobian."""
        return self.kinematics(self.check_q(q)).sphere_jz

    def clearances(self, q: NDArray, contact: bool = False) -> NDArray[np.float64]:
        """(S,) height of each sphere's bottom above table plus its margin, metres.

        Negative means a violation. Fingertip spheres get the contact margin
        when ``contact`` is True, the table margin otherwise.
        """
        c = self.sphere_centers(q)
        return (
            c[:, 2]
            - self.cell.table_z_m
            - self.sphere_radii
            - self.sphere_margins(contact)
        )

    def sphere_margins(self, contact: bool) -> NDArray[np.float64]:
        """(S,) margin of each sphere above the table, metres."""
        m = np.full(len(self.spheres), self.cell.table_margin_m)
        if contact:
            m[self.sphere_is_finger] = self.cell.contact_margin_m
        return m

    # -- the fast path of the controller --------------------------------------
    def _prepare_fast_path(self) -> None:
        """Index tables and point matrices for the one-pass fast path.

        ``pin.computeStaticRegressor`` returns, in one compiled call, the (3, 4 * 7)
        matrix ``[t_j R_j] / M`` of every joint placement (M: the model's total mass;
        it links the links' centres of mass to the robot's). A point fixed in joint
        j's frame at local ``p`` is then ``regressor @ col`` with ``col`` holding
        ``M * [1; p]`` in joint j's block (``M * [0; d]`` for a direction), so all
        sphere centres and the TCP pose come from one regressor call and one
        product, with no Boost.Python crossing per joint.
        """
        n_s = len(self.spheres)
        # the oMi path (sphere_centers, off the hot path): stacked placements @ local
        rows = 4 * self._parent_slot[None, :] + np.arange(3)[:, None]  # (3, S)
        self._center_take = (rows * n_s + np.arange(n_s)[None, :]).ravel()
        self._local_t = np.ascontiguousarray(self._sphere_local_h.T)  # (4, S)
        mass = float(pin.computeTotalMass(self.model))
        self._regressor_scale = mass
        # points (4, S + 4) in their joints' frames: sphere centres, then the TCP
        # placement's columns (x, y, z axes as directions, origin as a point)
        tcp_h = self.tcp_in_joint.homogeneous
        local = np.hstack([self._sphere_local_h.T, tcp_h])
        parents = [*self._sphere_parent.tolist(), *[self._tcp_joint] * 4]
        self._fast_cols = self.point_columns(local, parents)
        self._regressor_ok = False
        if mass > 0.0:
            pts = self.world_points(self.home_q, self._fast_cols)
            pin.forwardKinematics(self.model, self.data, self.home_q)
            ref = self._centers_t()
            self._regressor_ok = bool(np.allclose(pts[:, :n_s], ref, atol=1e-12))
        if not self._regressor_ok:
            log.warning("static regressor does not give the placements; slow FK path")
        # kinematics(): coefficient rows on the world Jacobian d.J (6, 7) per point
        # p: z velocity of a sphere centre [0 0 1 p_y -p_x 0]; TCP linear rows
        # J_v - [p]x J_w; TCP angular rows J_w
        self._kin_coef = np.zeros((n_s + 6, 6))
        self._kin_coef[:n_s, 2] = 1.0
        self._kin_coef[n_s : n_s + 3, 0:3] = np.eye(3)
        self._kin_coef[n_s + 3 :, 3:6] = np.eye(3)

    def point_columns(
        self, local_h: NDArray, parents: list[int]
    ) -> NDArray[np.float64]:
        """(4 * 7, P) columns for :meth:`world_points` of points fixed on joints.

        Args:
            local_h: (4, P) homogeneous points (w = 1) or directions (w = 0), each
                in the frame of its joint, metres.
            parents: (P,) the joint index (1..7) each point is fixed to.
        """
        local_h = np.asarray(local_h, dtype=float)
        if local_h.shape != (4, len(parents)):
            raise InvalidValueError(
                "local_h", local_h.shape, f"(4, {len(parents)}): one column per parent"
            )
        cols = np.zeros((4 * N_JOINTS, local_h.shape[1]))
        scale = self._regressor_scale if self._regressor_scale > 0.0 else 1.0
        for k, j in enumerate(parents):
            b = 4 * (j - 1)
            # the regressor block is [t R]: translation first, then the rotation
            cols[b, k] = scale * local_h[3, k]
            cols[b + 1 : b + 4, k] = scale * local_h[:3, k]
        return cols

    def world_points(
        self, q: NDArray, cols: NDArray, out: NDArray | None = None
    ) -> NDArray[np.float64]:
        """(3, P) base-frame points of ``cols`` (:meth:`point_columns`) at ``q``.

        Also leaves the world-frame joint Jacobian (6, 7) in ``self.data.J``. ``out``,
        if given, must be a C-contiguous (3, P) array.
        ``q`` must already be a (7,) float array (no validation: hot path).
        """
        m, d = self.model, self.data
        pin.computeJointJacobians(m, d, q)
        if getattr(self, "_regressor_ok", True):
            reg = pin.computeStaticRegressor(m, d, q)
        else:  # the same [t R] blocks, one joint at a time, scaled like the regressor
            o = d.oMi
            reg = np.hstack(
                [
                    np.column_stack([o[j].translation, o[j].rotation])
                    for j in range(1, N_JOINTS + 1)
                ]
            )
            if self._regressor_scale > 0.0:
                reg /= self._regressor_scale
        return np.dot(reg, cols, out=out)

    def _centers_t(self) -> NDArray[np.float64]:
        """(3, S) sphere centres from the joint placements in ``self.data``."""
        o = self.data.oMi
        stacked = np.concatenate([o[j].homogeneous for j in self._joint_ids])
        return (stacked @ self._local_t).take(self._center_take).reshape(3, -1)

    def _centers(self) -> NDArray[np.float64]:
        return self._centers_t().T

    def sphere_heights(self, q: NDArray) -> NDArray[np.float64]:
        """(S,) z of every sphere centre at ``q`` (7,) rad, metres (hot path, no checks)."""
        n_s = len(self.spheres)
        return self.world_points(q, self._fast_cols)[2, :n_s]

    def kinematics(self, q: NDArray) -> Kinematics:
        """TCP pose and Jacobian, sphere centres and z-Jacobians from one FK pass.

        ``q`` must already be a (7,) float array (no validation: hot path).
        """
        n_s = len(self.spheres)
        pts = self.world_points(q, self._fast_cols)  # (3, S + 4)
        coef = self._kin_coef
        c = pts[:, :n_s]
        coef[:n_s, 3] = c[1]
        np.negative(c[0], out=coef[:n_s, 4])
        x, y, z = pts[:, n_s + 3].tolist()
        coef[n_s : n_s + 3, 3:6] = ((0.0, z, -y), (-z, 0.0, x), (y, -x, 0.0))
        # d.J is the world-frame Jacobian: column k = [v_k; w_k] at the base origin,
        # so a point p moves at v_k + w_k x p
        rows = coef @ self.data.J
        jz = rows[:n_s]
        jz *= self._sphere_mask
        tcp = np.zeros((4, 4))
        tcp[:3] = pts[:, n_s:]
        tcp[3, 3] = 1.0
        return Kinematics(tcp, rows[n_s:], c.T.copy(), jz)
