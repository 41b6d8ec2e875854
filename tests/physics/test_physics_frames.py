"""Perception on MuJoCo's rendered frames: the classified state is the simulated one."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("mujoco", reason="the [physics] extra (mujoco) is not installed")

from bagbot.physics.world import PhysicsWorld

sys.path.insert(0, str(Path(__file__).parent))
from gl_check import require_offscreen_gl

from perception.pipeline import Perceiver
from perception.settings import PerceptionSettings
from plugins.states import TaskState


@pytest.fixture(scope="module")
def world() -> PhysicsWorld:
    require_offscreen_gl()
    w = PhysicsWorld(seed=3)
    yield w
    w.close()


def perceive(world: PhysicsWorld):
    p = Perceiver(
        PerceptionSettings(table_z_m=world.table_z_m), world.profile, world.camera
    )
    frame = world.observe()
    assert frame.depth_m is not None and frame.color_bgr.shape == (480, 640, 3)
    return p.perceive(frame)


def check(world: PhysicsWorld, step: int, expected: TaskState | None) -> None:
    world.reset(start_step=step)
    truth = world.truth()
    obs = perceive(world)
    if expected is not None:
        assert truth.state is expected, truth.to_dict()
    assert obs.state is truth.state, (obs.summary(), truth.to_dict())


def test_a_flat_bag_is_expanded_in_the_physics_and_in_the_frame(
    world: PhysicsWorld,
) -> None:
    """Step 2's flat bag: s1 by the physics and by perception of the rendered frame."""
    check(world, 2, TaskState.EXPANDED)


def test_depth_is_the_table_distance_off_the_bag(world: PhysicsWorld) -> None:
    """Rendered depth off the bag is the camera's height over the table (metres)."""
    world.reset(start_step=2)
    frame = world.observe()
    corner = float(frame.depth_m[5, 5])
    height = float(world.camera.position_m[2] - world.table_z_m)
    assert abs(corner - height) < 0.01 * height


@pytest.mark.slow
@pytest.mark.parametrize(
    ("step", "expected"),
    [
        (1, TaskState.FOLDED),
        (3, TaskState.OPENED),
        (4, None),  # where the cube comes to rest is the physics'
    ],
)
def test_each_set_up_is_classified_as_simulated(
    world: PhysicsWorld, step: int, expected: TaskState
) -> None:
    """Folded, opened, cube set in the mouth: perception agrees with the physics."""
    check(world, step, expected)


def test_the_world_is_registered_and_keeps_the_protocol(world: PhysicsWorld) -> None:
    """``--world mujoco`` is in the registry, and the physics world is a World."""
    from bagbot.registry import default_plugins
    from bagbot.world import World

    assert "mujoco" in default_plugins().worlds
    assert isinstance(world, World)
    assert world.info()["world"] == "mujoco"


@pytest.mark.slow
@pytest.mark.parametrize("step", [3, 4])
def test_a_reused_opened_set_up_is_the_one_made_at_that_pose(
    world: PhysicsWorld, step: int
) -> None:
    """[physics] reuse_setups: turned and shifted, the opened bag is within mm of one opened there, and in the same state."""
    import dataclasses

    import numpy as np

    made = PhysicsWorld(
        settings=dataclasses.replace(world.settings, reuse_setups=False), seed=3
    )
    try:
        for seed in (20, 21):
            got = []
            for w in (world, made):
                w.reset(seed=seed, start_step=step)
                got.append(
                    (
                        w.sim.bag_positions(),
                        w.sim.cube_position(),
                        w.truth().state,
                        perceive(w).state,
                    )
                )
            (bag_a, cube_a, *states_a), (bag_b, cube_b, *states_b) = got
            assert states_a == states_b, (seed, states_a, states_b)
            apart = np.linalg.norm(bag_a - bag_b, axis=1)
            assert np.median(apart) < 0.005, (seed, np.median(apart))
            assert np.linalg.norm(cube_a - cube_b) < 0.005
    finally:
        made.close()
    assert world.settings.reuse_setups and step in world._opened


@pytest.mark.slow  # about 2 min of CPU: two folds made once and at each pose, resting
def test_a_reused_folded_set_up_is_the_one_made_at_that_pose(
    world: PhysicsWorld,
) -> None:
    """[physics] fold_levels: a fold level's bag, turned and shifted, is within mm of one folded there, in the same state, and at rest."""
    import dataclasses

    import numpy as np

    for seed in (40, 3):  # the 2 cm and the 4 cm level (the slowest to sleep)
        world.reset(seed=seed, start_step=1)
        fold = world.pose["fold_v_m"]
        assert np.isclose(world.fold_lines_m, fold).any(), fold
        bag_a = world.sim.bag_positions()
        states_a = (world.truth().state, perceive(world).state)
        assert states_a == (TaskState.FOLDED, TaskState.FOLDED), (seed, states_a)
        for _ in range(50):
            world.sim.step(1)
            if world.sim.bag_asleep():
                break
        assert world.sim.bag_asleep(), (seed, np.abs(world.sim.bag_velocities()).max())
        made = PhysicsWorld(
            settings=dataclasses.replace(world.settings, reuse_setups=False),
            seed=3,
            fold_range_m=(fold, fold),  # the same draws, at the level
        )
        try:
            made.reset(seed=seed, start_step=1)
            assert made.pose == world.pose
            states_b = (made.truth().state, perceive(made).state)
            apart = np.linalg.norm(bag_a - made.sim.bag_positions(), axis=1)
        finally:
            made.close()
        assert states_a == states_b, (seed, states_a, states_b)
        assert np.median(apart) < 0.005, (seed, np.median(apart))


@pytest.mark.slow  # about 20 s of CPU: the opened set-up made once, placed twice
def test_the_reused_step_3_set_up_is_made_at_rest_and_sleeps_once_placed(
    world: PhysicsWorld,
) -> None:
    """physics.setup_sleep_s: step 3's opened bag is kept at rest (zero velocities) and sleeps within a few steps at each pose."""
    import numpy as np

    for seed in (30, 31):
        world.reset(seed=seed, start_step=3)
        assert not np.any(world._opened[3].velocities_m_s), "made at rest"
        for _ in range(50):
            world.sim.step(1)
            if world.sim.bag_asleep():
                break
        assert world.sim.bag_asleep(), (seed, np.abs(world.sim.bag_velocities()).max())
        assert perceive(world).state == TaskState.OPENED


def test_the_object_point_is_the_rendered_cubes_top_face_centre(
    world: PhysicsWorld,
) -> None:
    """On MuJoCo's frame, P_s2's point is within 3 mm of the cube's top centre; its blob centroid is not."""
    world.reset(seed=100, start_step=2)
    top = world.sim.cube_position() + np.array(
        [0.0, 0.0, world.settings.cube_size_m / 2]
    )
    frame = world.observe()
    off = {}
    for mode in ("top_face", "centroid"):
        settings = PerceptionSettings(table_z_m=world.table_z_m, object_point=mode)
        point = Perceiver(settings, world.profile, world.camera).perceive(frame)
        off[mode] = float(np.linalg.norm(np.array(point.object_point.position_m) - top))
    assert off["top_face"] < 3e-3 < 5e-3 < off["centroid"], off
