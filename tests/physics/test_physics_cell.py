"""The physics cell: the driver streams certified plans, the gate stands first, the monitor watches."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("mujoco", reason="the [physics] extra (mujoco) is not installed")

from bagbot.physics.driver import PhysicsDriver
from bagbot.physics.settings import PhysicsSettings
from bagbot.physics.sim import CellSim
from motion.cell import Cell
from motion.errors import PlanNotCheckedError
from motion.plan import Plan, Segment
from motion.planner import Planner
from motion.trajectory import Trajectory
from perception.geometry import default_camera
from plugins.states import Primitive


@pytest.fixture(scope="module")
def planner() -> Planner:
    return Planner()


@pytest.fixture()
def driver(planner: Planner) -> PhysicsDriver:
    sim = CellSim(planner.cell, default_camera(), with_bag=False)
    d = PhysicsDriver(sim, model=planner.model)
    d.connect()
    d.set_joint_state(planner.start_q)
    return d


def random_plans(planner: Planner, n: int, seed: int) -> list[Plan]:
    """``n`` certified plans of random pairs at random points over the table."""
    rng = np.random.default_rng(seed)
    pairs = [
        ("grasp", "lift"),
        ("scratch", "drag"),
        ("pick", "place"),
        ("close", "carry"),
    ]
    plans: list[Plan] = []
    while len(plans) < n:
        first, second = pairs[int(rng.integers(len(pairs)))]
        at = (rng.uniform(0.4, 0.72), rng.uniform(-0.3, 0.3), rng.uniform(0.0, 0.05))
        to = (rng.uniform(0.4, 0.72), rng.uniform(-0.3, 0.3), rng.uniform(0.05, 0.35))
        try:
            plan = planner.plan_primitive(first, at, to_m=to, complementary=second)
        except Exception:
            continue
        plans.append(plan)
    return plans


def test_a_certified_plan_runs_and_reports_the_simulated_tcp(
    planner: Planner, driver: PhysicsDriver
) -> None:
    """The executed TCP at each segment end is the simulated one, near the planned end."""
    plan = planner.plan_primitive(
        "grasp", (0.5, 0.05, 0.01), to_m=(0.5, 0.05, 0.3), complementary="lift"
    )
    result = driver.execute(plan)
    assert result.success
    assert [e[1] for e in result.tcp_events_m] == [s.name for s in plan.segments]
    for (_, _, tcp), seg in zip(result.tcp_events_m, plan.segments, strict=True):
        planned = planner.model.tcp_position(seg.trajectory.q[-1])
        assert np.linalg.norm(np.array(tcp) - planned) < 0.01
    assert 0.0 < result.max_tracking_error_rad < 0.02
    assert len(driver.last_tracking_rad) == len(plan.segments)
    assert driver.last_contacts == []
    assert np.allclose(
        driver.sim.arm_q(), plan.segments[-1].trajectory.q[-1], atol=0.02
    )


def test_the_gate_refuses_an_uncertified_plan_and_nothing_moves(
    planner: Planner, driver: PhysicsDriver
) -> None:
    """A plan without the check's pass never reaches the servos."""
    plan = planner.plan_primitive(
        "grasp", (0.5, 0.05, 0.01), to_m=(0.5, 0.05, 0.3), complementary="lift"
    )
    forged = Plan(plan.primary, plan.complementary, plan.segments, plan.gripper_events)
    before = driver.sim.arm_q()
    steps = driver.sim.steps
    with pytest.raises(PlanNotCheckedError):
        driver.execute(forged)
    assert driver.sim.steps == steps
    assert np.array_equal(driver.sim.arm_q(), before)


def colliding_plan(planner: Planner) -> Plan:
    """A joint move that drives the gripper into the table (never from the planner)."""
    q0 = planner.start_q
    q1 = q0 + np.array([0.0, 0.6, 0.0, 0.0, 0.0, 0.0, 0.0])
    assert planner.model.tcp_position(q1)[2] < -0.05
    t = np.linspace(0.0, 2.0, 41)
    s = (1 - np.cos(np.pi * t / 2.0)) / 2
    q = q0 + np.outer(s, q1 - q0)
    qd = np.gradient(q, t, axis=0)
    qdd = np.gradient(qd, t, axis=0)
    seg = Segment(Primitive.GRASP, "forced", Trajectory(t, q, qd, qdd), contact=False)
    return Plan(Primitive.GRASP, None, (seg,))


def test_the_monitor_fires_on_a_plan_made_to_collide(
    planner: Planner, driver: PhysicsDriver
) -> None:
    """Streaming a plan into the table (the gate bypassed on purpose) records the contacts."""
    plan = colliding_plan(planner)
    with pytest.raises(Exception):  # noqa: B017 - the gate refuses it first
        driver.execute(plan)
    driver.stream(plan)
    kinds = {c.kind for c in driver.last_contacts}
    assert driver.last_contacts, "no table contact recorded"
    assert kinds & {"finger", "palm", "arm"}
    assert all(c.segment == "forced" for c in driver.last_contacts)


def test_a_plan_that_diverges_keeps_its_contacts_and_leaves_no_contact_phase(
    planner: Planner, driver: PhysicsDriver, monkeypatch: pytest.MonkeyPatch
) -> None:
    """A physics error in a contact segment: the table contacts seen before it are kept, and the driver is idle, out of contact phase."""
    from bagbot.physics.errors import PhysicsDivergedError

    forced = colliding_plan(planner).segments[0]  # records forbidden contacts
    then = Segment(Primitive.GRASP, "descend", forced.trajectory, contact=True)
    plan = Plan(Primitive.GRASP, None, (forced, then))
    step = driver.sim.step

    def diverging(n: int = 1) -> None:
        if driver.segment == "descend":
            raise PhysicsDivergedError("a bad velocity (test)", 0, "", 0.0, 0.002)
        step(n)

    monkeypatch.setattr(driver.sim, "step", diverging)
    with pytest.raises(PhysicsDivergedError):
        driver.stream(plan)
    assert driver.segment == "idle" and not driver._contact_phase
    assert driver.last_contacts, "the contacts before the error are lost"
    assert {c.segment for c in driver.last_contacts} == {"forced"}


def test_random_certified_plans_touch_no_table(
    planner: Planner, driver: PhysicsDriver
) -> None:
    """A few random certified plans: no arm, palm or out-of-phase finger contact with the table."""
    for plan in random_plans(planner, 3, seed=7):
        driver.set_joint_state(plan.segments[0].trajectory.q[0])
        result = driver.execute(plan)
        assert result.success
        assert driver.last_contacts == [], [c.to_dict() for c in driver.last_contacts]


@pytest.mark.slow
def test_two_hundred_random_certified_plans_touch_no_table(
    planner: Planner, driver: PhysicsDriver
) -> None:
    """200 random certified plans: the contact monitor records nothing."""
    worst = 0.0
    for plan in random_plans(planner, 200, seed=11):
        driver.set_joint_state(plan.segments[0].trajectory.q[0])
        result = driver.execute(plan)
        worst = max(worst, result.max_tracking_error_rad)
        assert driver.last_contacts == [], [c.to_dict() for c in driver.last_contacts]
    assert worst < 0.05


@pytest.fixture(scope="module")
def cube_sim() -> CellSim:
    return CellSim(Cell(), default_camera())


@pytest.mark.parametrize("axis", [(1.0, 0.3, 0.0), (1.0, 1.0, 0.5)])
@pytest.mark.parametrize("tilt_rad", [0.15, 0.35, 0.65, 1.15])
def test_a_cube_dropped_on_an_edge_comes_to_rest(
    cube_sim: CellSim, axis: tuple[float, float, float], tilt_rad: float
) -> None:
    """A tilted cube dropped 3.5 cm onto the table is at rest on a face within 1 s (no spin-up)."""
    import mujoco

    sim = cube_sim
    m, d = sim.model, sim.data
    sim.reset()
    quat = np.zeros(4)
    mujoco.mju_axisAngle2Quat(quat, np.array(axis), tilt_rad)
    adr = m.jnt_qposadr[m.body_jntadr[sim.cube_body]]
    sim.set_cube((0.55, -0.33, sim.cell.table_z_m + 0.06))
    d.qpos[adr + 3 : adr + 7] = quat
    sim.forward()
    dof = m.jnt_dofadr[m.body_jntadr[sim.cube_body]]
    sim.step(sim.steps_for(1.0))
    speed = float(np.linalg.norm(d.qvel[dof : dof + 6]))
    # with the cube-table pair at condim 3 (or 6 with 1e-4 m rolling friction)
    # some of these drops still spun at 5-23 rad/s here
    assert speed < 0.05, speed
    assert abs(sim.cube_position()[2] - (sim.cell.table_z_m + 0.025)) < 0.002


def test_the_noslip_hold_is_on_only_while_the_fingers_squeeze_no_cloth(
    cube_sim: CellSim,
) -> None:
    """Open: off; closed on nothing: hold_noslip_iterations; a cloth weld active: off again."""
    sim = cube_sim
    sim.reset()
    hold = sim.settings.hold_noslip_iterations
    assert hold > 0
    sim.set_fingers(1.0)
    sim.step()
    assert not sim.holding() and sim.model.opt.noslip_iterations == 0
    sim.set_fingers(0.0)
    sim.step()
    assert sim.holding() and sim.model.opt.noslip_iterations == hold
    sim.data.eq_active[sim.weld_ids[0]] = 1  # as ClothWeld.attach leaves it
    try:
        assert not sim.holding()
    finally:
        sim.data.eq_active[sim.weld_ids[0]] = 0
    sim.set_fingers(1.0)
    sim.step()
    assert sim.model.opt.noslip_iterations == 0


def test_the_noslip_hold_can_be_switched_off() -> None:
    """hold_noslip_iterations = 0: the option stays 0 with the fingers closed."""
    sim = CellSim(Cell(), default_camera(), PhysicsSettings(hold_noslip_iterations=0))
    sim.set_fingers(0.0)
    sim.step(5)
    assert sim.model.opt.noslip_iterations == 0


@pytest.mark.parametrize("table_mu", [0.3, 0.5])
def test_the_table_decides_the_cloths_friction_on_it_and_cloth_keeps_its_own(
    table_mu: float,
) -> None:
    """Cloth on the table slides at table_friction, cloth on cloth and the cube at their own."""
    settings = PhysicsSettings(table_friction=table_mu)
    sim = CellSim(Cell(), default_camera(), settings)
    sim.step(5)
    d, table, flex = sim.data, sim.geoms.table, sim.flex_id
    on_table, on_cloth, cube = [], [], []
    for i in range(d.ncon):
        c = d.contact[i]
        mu = float(c.friction[0])
        if table in c.geom and flex in c.flex:
            on_table.append(mu)
        elif c.flex[0] == flex and c.flex[1] == flex:
            on_cloth.append(mu)
        elif set(c.geom) == {table, sim.geoms.cube}:
            cube.append(mu)
    assert on_table and on_cloth and cube, (len(on_table), len(on_cloth), len(cube))
    assert np.allclose(on_table, table_mu)
    assert np.allclose(on_cloth, settings.cloth_friction)
    assert np.allclose(cube, settings.cube_friction)


@pytest.mark.parametrize("gripper", ["3f", "2f85"])
def test_the_fingers_close_along_the_path_the_plan_check_covers(gripper: str) -> None:
    """Closed on nothing, a 2F-85 pad ends at its closed sphere, a 3F tip half a radius short of the tool axis."""
    import mujoco

    from motion.grippers import gripper_geometry

    cell = Cell(gripper=gripper)
    sim = CellSim(cell, default_camera(), with_bag=False)
    spheres = {s.name: s for s in gripper_geometry(gripper).spheres}
    sim.set_fingers(0.0)
    sim.step(sim.steps_for(1.0))
    assert np.all(sim.finger_closure() > 0.95), sim.finger_closure()
    flange = mujoco.mj_name2id(sim.model, mujoco.mjtObj.mjOBJ_BODY, "gripper")
    R, p0 = sim.data.xmat[flange].reshape(3, 3), sim.data.xpos[flange]
    for g in sim.geoms.fingertips:
        name = mujoco.mj_id2name(sim.model, mujoco.mjtObj.mjOBJ_GEOM, g)
        local = R.T @ (sim.data.geom_xpos[g] - p0) - (0.0, 0.0, cell.gripper_mount_m)
        closed = spheres.get(name.removesuffix("_open") + "_closed")
        # a pad with a closed posture ends there, 14 mm lower than open
        if name.endswith("_open") and closed is not None:
            assert np.allclose(local, closed.offset_m, atol=0.002), (name, local)
        else:  # half a radius short of the axis, at the open depth
            r = spheres[name].radius_m
            assert np.hypot(local[0], local[1]) == pytest.approx(r / 2, abs=0.002)
            assert local[2] == pytest.approx(spheres[name].offset_m[2], abs=0.002)


@pytest.mark.parametrize(
    ("names", "expected"),
    [
        (
            ("finger_left", "fingertip_left_closed"),
            "'fingertip_left_open' of the same finger",
        ),
        (
            ("fingertip_left_open", "fingertip_left_closed", "fingertip_left_closed"),
            "one _closed sphere per finger",
        ),
        (
            ("fingertip_left_open", "fingertip_right_closed"),
            "an _open sphere of the same finger",
        ),
    ],
)
def test_a_closed_pad_without_its_open_pad_is_refused(
    monkeypatch: pytest.MonkeyPatch, names: tuple[str, ...], expected: str
) -> None:
    """A _closed sphere pairs with the _open sphere of its name; an orphan or a second one is named."""
    from types import SimpleNamespace

    from bagbot.physics import scene
    from plugins.errors import InvalidValueError

    spheres = [
        SimpleNamespace(
            name=n, offset_m=(0.0, 0.04 - 0.01 * k, 0.13 + 0.01 * k), radius_m=0.01
        )
        for k, n in enumerate(names)
    ]
    monkeypatch.setattr(
        scene, "gripper_geometry", lambda g: SimpleNamespace(spheres=spheres)
    )
    with pytest.raises(InvalidValueError, match="closed pad") as err:
        scene.fingers_of("test")
    assert expected in str(err.value)
