"""The MJCF of the cell: the iiwa 14 from the project's URDF, the gripper, table, cube, camera, bag.

The arm is imported from ``motion/data/iiwa14.urdf`` (MuJoCo reads URDF), its
collision spheres become sphere geoms, and the model gets:

* position servos on the seven joints: a PD on the streamed trajectory,
  ``kp`` on the position and ``kv`` on the velocity of each sample (two
  actuators per joint), torques clipped to the URDF's effort limits; the arm's
  own gravity compensation (the iiwa's controller has one) as ``gravcomp``;
* the cell's gripper (``motion/data/grippers.toml``): its palm spheres on the
  flange, each finger a body on a slide joint toward the tool axis (or along
  its pad's path to a ``_closed`` posture, the 2F-85's), carrying that
  finger's spheres, driven by a force-limited position servo (a squeeze,
  not an over-driven closing, which passes through cloth); friction fingertips;
* the table (black, top at ``table_z_m``), the 5 cm cube (red), the cloth bag
  (:mod:`bagbot.physics.bag`, white, green labels at the mouth);
* the overhead camera at the cell camera's pose and field of view.

Collision bits: the cube collides with everything; the arm and finger geoms
with the table, the cube and the cloth (never with each other); the cloth
(``CLOTH_BIT``) with the cube, itself and the robot, so the grasp can switch
finger-cloth contacts off while a weld holds the cloth. The table meets the
cloth only through one sphere per cloth vertex (``VERTEX_BIT``, added in
:class:`bagbot.physics.sim.CellSim`): a flex triangle on the table makes three
contacts, so each vertex had about six, the flat bag 453 where 137 do.
"""

from __future__ import annotations

import math
import re
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from bagbot.physics.bag import BagMesh
from bagbot.physics.settings import PhysicsSettings
from motion.cell import Cell
from motion.grippers import gripper_geometry
from motion.model import JOINT_NAMES, urdf_path
from perception.geometry import CameraModel
from plugins.errors import InvalidValueError

#: RGBA of the scene's parts; the segmentation colours of the Bag 1 profile.
TABLE_RGBA = "0 0 0 1"
BAG_RGBA = "1 1 1 1"
LABEL_RGBA = "0.5 1 0 1"  # OpenCV hue 45, as perception.render draws labels
CUBE_RGBA = "0.9 0 0 1"
ARM_RGBA = "0.12 0.12 0.14 1"  # dark grey: neither bag nor label nor cube

#: Torsional and rolling friction of the cube on the table, m (a 5 cm face
#: resists spinning with about mu N x 1.9 cm; a face resists rolling until it tips).
CUBE_SPIN_M, CUBE_ROLL_M = 0.02, 0.001
#: Half the table box's depth, m. A box pushes a penetrating body out through
#: its nearest face, so the box is deep: a cloth vertex that a closing pinch
#: presses 5-17 mm (in CLOSE+CARRY for a moment up to 238 mm) into the top
#: comes back out of the top. A 4 cm box let such
#: vertices through its bottom, where they hung under the table (one 22 cm
#: down) and held the bag there (docs/physics-world.md, "The table").
TABLE_HALF_DEPTH_M = 0.25
#: The table box's centre (x, y) in the base frame and its half extent in x and y, m.
TABLE_CENTRE_XY_M = (0.45, 0.0)
TABLE_HALF_SIZE_M = 0.9


def over_table(xy_m: NDArray[np.float64]) -> NDArray[np.bool_]:
    """Which of the (N, 2) points (base frame, m) lie over the table box's top face."""
    d = np.abs(np.asarray(xy_m, dtype=float) - np.asarray(TABLE_CENTRE_XY_M))
    return np.all(d <= TABLE_HALF_SIZE_M, axis=1)


#: Collision bits (MuJoCo collides a pair when contype & conaffinity match either way).
WORLD_BIT, ROBOT_BIT, CLOTH_BIT, TABLE_BIT, VERTEX_BIT = "1", "2", "4", "8", "16"
WORLD_HITS = "7"  # the cube: everything but the cloth's vertex spheres
TABLE_HITS = "19"  # the table: cube, robot, the cloth's vertex spheres (not the flex)
ROBOT_HITS = "5"  # arm, palm, fingers: table, cube, cloth (not each other)
CLOTH_HITS = "5"  # cloth: table, cube, itself; the robot through ROBOT_HITS
#: A finger's conaffinity while a weld holds the cloth: table and cube only.
FINGER_HITS_WELDED = 1


@dataclass(frozen=True)
class FingerSpec:
    """One finger: its slide axis (unit, mounting frame) and its spheres."""

    name: str
    axis: tuple[float, float, float]
    travel_m: float
    spheres: tuple[Any, ...]


def fingers_of(gripper: str) -> tuple[tuple[Any, ...], tuple[FingerSpec, ...]]:
    """Split the gripper's spheres into the palm and the fingers.

    A sphere named ``finger_<k>...`` or ``fingertip_<k>...`` belongs to finger
    ``k``. A sphere ``<name>_closed`` is the closed posture of the pad
    ``<name>_open``: its finger then slides along the straight line from one
    to the other (the 2F-85's linkage lowers its pads 14 mm as they close),
    and the closed sphere itself is left out (the slide moves the open one
    there). A finger without one slides toward the tool axis until its tip
    sphere touches it. A ``_closed`` sphere without its ``_open`` pad, or a
    second one for a finger, is an InvalidValueError.
    """
    geometry = gripper_geometry(gripper)
    palm, groups, closed = [], {}, {}
    for s in geometry.spheres:
        m = re.match(r"finger(?:tip)?_([a-z0-9]+)", s.name)
        if m is None:
            palm.append(s)
        elif s.name.endswith("_closed"):
            if m.group(1) in closed:
                raise InvalidValueError(
                    "closed pad",
                    s.name,
                    f"one _closed sphere per finger {m.group(1)!r}",
                )
            closed[m.group(1)] = s
        else:
            groups.setdefault(m.group(1), []).append(s)
    fingers = []
    for key, spheres in groups.items():
        tip = max(spheres, key=lambda s: s.offset_m[2])
        axis: tuple[float, float, float]
        if key in closed:
            pad = closed.pop(key)
            open_name = pad.name.removesuffix("_closed") + "_open"
            tip = next((s for s in spheres if s.name == open_name), None)
            if tip is None:
                raise InvalidValueError(
                    "closed pad", pad.name, f"a sphere {open_name!r} of the same finger"
                )
            path = np.subtract(pad.offset_m, tip.offset_m, dtype=float)
            travel = float(np.linalg.norm(path))
            if travel < 1e-6:
                raise InvalidValueError(
                    "closed pad", pad.name, f"a posture away from {open_name!r}"
                )
            ux, uy, uz = (float(v) for v in path / travel)
            axis = (ux, uy, uz)
        else:
            xy = np.array(tip.offset_m[:2], dtype=float)
            norm = float(np.linalg.norm(xy))
            if norm < 1e-6:
                raise InvalidValueError("finger", key, "a fingertip off the tool axis")
            axis = (float(-xy[0] / norm), float(-xy[1] / norm), 0.0)
            travel = max(norm - tip.radius_m * 0.5, 0.005)
        fingers.append(FingerSpec(key, axis, travel, tuple(spheres)))
    if closed:  # a closed posture of no finger's open pad
        pad = next(iter(closed.values()))
        raise InvalidValueError(
            "closed pad", pad.name, "an _open sphere of the same finger"
        )
    return tuple(palm), tuple(fingers)


def _fmt(values: Any) -> str:
    return " ".join(f"{float(v):.6g}" for v in np.ravel(values))


def _arm_xml() -> ET.Element:
    """The URDF as MJCF (fixed links kept as bodies, so the flange body exists)."""
    import mujoco

    text = urdf_path().read_text(encoding="utf-8")
    text = re.sub(
        r"(<robot[^>]*>)",
        r'\1<mujoco><compiler fusestatic="false" discardvisual="false"/></mujoco>',
        text,
        count=1,
    )
    spec = mujoco.MjSpec.from_string(text)
    spec.compile()
    return ET.fromstring(spec.to_xml())


def camera_xml(camera: CameraModel) -> ET.Element:
    """A MuJoCo camera at ``camera``'s pose: MuJoCo looks down -z with y up (OpenCV: +z, y down)."""
    intr = camera.intrinsics
    if abs(intr.ppx - intr.width / 2) > 1.0 or abs(intr.ppy - intr.height / 2) > 1.0:
        raise InvalidValueError(
            "camera principal point",
            (intr.ppx, intr.ppy),
            f"the image centre ({intr.width / 2}, {intr.height / 2}) within 1 px",
        )
    T = np.asarray(camera.T_base_camera, dtype=float)
    R = T[:3, :3] @ np.diag([1.0, -1.0, -1.0])
    fovy = math.degrees(2 * math.atan(intr.height / 2 / intr.fy))
    return ET.Element(
        "camera",
        name="overhead",
        pos=_fmt(T[:3, 3]),
        xyaxes=_fmt(np.concatenate([R[:, 0], R[:, 1]])),
        fovy=f"{fovy:.6g}",
    )


def build_xml(
    cell: Cell,
    camera: CameraModel,
    settings: PhysicsSettings,
    bag: BagMesh | None,
    bag_origin_m: tuple[float, float, float] = (0.55, 0.0, 0.0),
) -> str:
    """The cell's MJCF text (see the module docstring)."""
    root = _arm_xml()
    root.set("model", "bagbot_cell")
    option = ET.SubElement(
        root,
        "option",
        timestep=f"{settings.timestep_s:g}",
        integrator=settings.integrator,
        cone="elliptic",
        impratio="10",
        solver={"cg": "CG", "newton": "Newton"}[settings.solver],
        iterations=f"{settings.solver_iterations:d}",
        ls_iterations="10",
        sleep_tolerance=f"{settings.sleep_tolerance:g}",
    )
    # resting bodies (the settled bag, the cube) sleep until something touches
    # them: a settled cloth costs nothing while the arm moves elsewhere
    # no auto-reset: MuJoCo would put an unstable state back to the initial one
    # and go on, mid-plan; CellSim.step raises PhysicsDivergedError instead
    ET.SubElement(
        option,
        "flag",
        sleep="enable" if settings.sleep else "disable",
        autoreset="disable",
    )
    ET.SubElement(root, "size", memory="256M")  # a folded cloth makes many contacts
    visual = ET.SubElement(root, "visual")
    ET.SubElement(
        visual,
        "headlight",
        ambient="0.75 0.75 0.75",
        diffuse="0.25 0.25 0.25",
        specular="0 0 0",
    )
    ET.SubElement(visual, "quality", shadowsize="0")
    ET.SubElement(visual, "map", znear="0.01", zfar="5")
    default = ET.SubElement(root, "default")
    ET.SubElement(
        default, "geom", rgba=ARM_RGBA, contype=ROBOT_BIT, conaffinity=ROBOT_HITS
    )
    worldbody = root.find("worldbody")
    assert worldbody is not None
    for body in worldbody.iter("body"):
        if body.get("name", "").startswith("lbr_link"):
            body.set("gravcomp", "1")
    for joint in worldbody.iter("joint"):
        joint.set("armature", f"{settings.arm_armature:g}")
        joint.set("damping", f"{settings.arm_damping:g}")
    # the flange: palm spheres, fingers and the TCP site (the "tcp" body goes)
    gripper = next(b for b in worldbody.iter("body") if b.get("name") == "gripper")
    gripper.set("gravcomp", "1")
    for child in list(gripper):
        if child.tag == "body":
            gripper.remove(child)
    mount = cell.gripper_mount_m
    palm, fingers = fingers_of(cell.gripper)
    for s in palm:
        ET.SubElement(
            gripper,
            "geom",
            name=f"palm_{s.name}",
            type="sphere",
            size=f"{s.radius_m:g}",
            pos=_fmt((s.offset_m[0], s.offset_m[1], s.offset_m[2] + mount)),
        )
    ET.SubElement(
        gripper,
        "site",
        name="tcp",
        pos=_fmt((0.0, 0.0, cell.tcp_offset_m)),
        size="0.005",
        group="3",
    )
    for f in fingers:
        body = ET.SubElement(gripper, "body", name=f"finger_{f.name}", gravcomp="1")
        ET.SubElement(
            body,
            "joint",
            name=f"finger_{f.name}_slide",
            type="slide",
            axis=_fmt(f.axis),
            range=f"0 {f.travel_m:g}",
            damping="5",
            armature="0.01",
        )
        ET.SubElement(
            body, "inertial", pos="0 0 0.15", mass="0.05", diaginertia="1e-5 1e-5 1e-5"
        )
        for s in f.spheres:
            tip = s.name.startswith("fingertip")
            ET.SubElement(
                body,
                "geom",
                name=s.name,
                type="sphere",
                size=f"{s.radius_m:g}",
                pos=_fmt((s.offset_m[0], s.offset_m[1], s.offset_m[2] + mount)),
                friction=f"{settings.finger_friction:g} 0.02 0.001"
                if tip
                else "0.5 0.005 0.0001",
                rgba="0.2 0.2 0.22 1",
            )
    # table, cube, camera, lights
    t = cell.table_z_m
    ET.SubElement(
        worldbody,
        "geom",
        name="table",
        type="box",
        size=_fmt((TABLE_HALF_SIZE_M, TABLE_HALF_SIZE_M, TABLE_HALF_DEPTH_M)),
        pos=_fmt((*TABLE_CENTRE_XY_M, t - TABLE_HALF_DEPTH_M)),
        rgba=TABLE_RGBA,
        # with vertex spheres the table stops meeting the flex's triangles
        contype=TABLE_BIT if settings.vertex_table_contact else WORLD_BIT,
        conaffinity=TABLE_HITS if settings.vertex_table_contact else WORLD_HITS,
        # the table's friction decides its contacts (the cloth's above all):
        # cloth slides on the table top more easily than on cloth. The priority
        # also gives those contacts the table's default solref (0.02 s, not the
        # mixed 0.015) and the fingertips its friction (docs/physics-world.md)
        friction=f"{settings.table_friction:g} 0.005 0.0001",
        priority="1",
    )
    cube = ET.SubElement(
        worldbody, "body", name="cube", pos=_fmt((0.55, -0.33, t + 0.025))
    )
    ET.SubElement(cube, "freejoint", name="cube_free")
    half = settings.cube_size_m / 2
    ET.SubElement(
        cube,
        "geom",
        name="cube",
        type="box",
        size=_fmt((half, half, half)),
        mass=f"{settings.cube_mass_kg:g}",
        friction=f"{settings.cube_friction:g} 0.005 0.0001",
        rgba=CUBE_RGBA,
        contype=WORLD_BIT,
        conaffinity=WORLD_HITS,
    )
    # the cube meets the table with torsional (2 cm) and rolling (1 mm) friction
    # too: with condim 3 (elliptic cones, impratio 10) a cube landing on an edge
    # or a corner spun up to 23 rad/s and hopped for 2 s (23 of 52 drops); with
    # these every drop is at rest within 1 s. Only this pair: the cube on the
    # cloth keeps condim 3 (docs/physics-world.md)
    contact = ET.SubElement(root, "contact")
    ET.SubElement(contact, "exclude", body1="world", body2="cube")
    mu = settings.cube_friction
    ET.SubElement(
        contact,
        "pair",
        geom1="table",
        geom2="cube",
        condim="6",
        friction=f"{mu:g} {mu:g} {CUBE_SPIN_M:g} {CUBE_ROLL_M:g} {CUBE_ROLL_M:g}",
    )
    worldbody.append(camera_xml(camera))
    # the set-up hand: a kinematic body that re-arranges the cloth between
    # episodes, as the authors' human does (never during a plan)
    ET.SubElement(worldbody, "body", name="setup_hand", mocap="true", pos="0.55 0 0.5")
    if bag is not None:
        worldbody.append(bag_xml(bag, settings, bag_origin_m))
    # actuators: PD servo per joint (position + velocity), a squeeze per finger
    actuator = ET.SubElement(root, "actuator")
    efforts = _efforts(worldbody)
    for name in JOINT_NAMES:
        lim = efforts[name]
        ET.SubElement(
            actuator,
            "position",
            name=f"{name}_pos",
            joint=name,
            kp=f"{settings.arm_kp:g}",
            forcerange=f"{-lim:g} {lim:g}",
            forcelimited="true",
            ctrlrange="-3.2 3.2",
        )
    for name in JOINT_NAMES:
        lim = efforts[name]
        ET.SubElement(
            actuator,
            "velocity",
            name=f"{name}_vel",
            joint=name,
            kv=f"{settings.arm_kv:g}",
            forcerange=f"{-lim:g} {lim:g}",
            forcelimited="true",
            ctrlrange="-3 3",
        )
    for f in fingers:
        ET.SubElement(
            actuator,
            "position",
            name=f"finger_{f.name}",
            joint=f"finger_{f.name}_slide",
            kp=f"{settings.finger_kp:g}",
            kv=f"{settings.finger_kv:g}",
            forcerange=f"{-settings.finger_force_n:g} {settings.finger_force_n:g}",
            forcelimited="true",
            ctrlrange=f"0 {f.travel_m:g}",
        )
    # a pool of inactive point welds (vertex to flange) for the grasp
    equality = root.find("equality")
    if equality is None:
        equality = ET.SubElement(root, "equality")
    if bag is not None:
        for k in range(settings.weld_pool):
            ET.SubElement(
                equality,
                "connect",
                name=f"grasp_weld_{k}",
                body1="bag_0",
                body2="gripper",
                anchor="0 0 0",
                active="false",
                solref="0.01 1",
            )
    return ET.tostring(root, encoding="unicode")


def _efforts(worldbody: ET.Element) -> dict[str, float]:
    out = {}
    for joint in worldbody.iter("joint"):
        rng = joint.get("actuatorfrcrange")
        if rng and joint.get("name") in JOINT_NAMES:
            out[joint.get("name", "")] = float(rng.split()[1])
    return out


def bag_xml(
    bag: BagMesh, settings: PhysicsSettings, origin_m: tuple[float, float, float]
) -> ET.Element:
    """The bag as a ``flexcomp`` of its mesh, its labels as visual discs on vertex bodies."""
    points = bag.points_m + np.asarray(origin_m, dtype=float)
    flex = ET.Element(
        "flexcomp",
        name="bag",
        type="direct",
        dim="2",
        point=_fmt(points),
        element=" ".join(str(int(v)) for v in bag.triangles.ravel()),
        radius=f"{settings.cloth_radius_m:g}",
        mass=f"{settings.bag_mass_kg:g}",
        rgba=BAG_RGBA,
    )
    ET.SubElement(
        flex,
        "contact",
        selfcollide="auto" if settings.self_collision else "none",
        # the pair takes the larger condim: only cloth on cloth drops to 1
        condim="3" if settings.cloth_self_friction else "1",
        friction=f"{settings.cloth_friction:g}",
        solref="0.01 1",
        contype=CLOTH_BIT,
        conaffinity=CLOTH_HITS,
    )
    edge = {"equality": "true"}
    if settings.integrator != "discrete":  # the discrete integrator takes none
        edge["damping"] = f"{settings.edge_damping:g}"
    ET.SubElement(flex, "edge", **edge)
    if settings.bend_young_pa > 0:  # a cloth that resists bending (MuJoCo's shell)
        ET.SubElement(
            flex,
            "elasticity",
            young=f"{settings.bend_young_pa:g}",
            poisson="0",
            thickness=f"{settings.bend_thickness_m:g}",
            elastic2d="bend",
        )
    return flex
