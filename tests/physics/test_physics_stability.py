"""An unstable simulation is an error naming where, never MuJoCo's silent reset to the start.

MuJoCo's auto-reset would put the arm and the bag back to the model's initial
state in the middle of a plan and go on. The world switches it off; a NaN,
Inf or huge value (or dropped contacts) raises PhysicsDivergedError, the loop
logs that execution as failed, and the next set-up starts clean.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("mujoco", reason="the [physics] extra (mujoco) is not installed")

import mujoco

from bagbot.config import RunConfig
from bagbot.physics.errors import PhysicsDivergedError
from bagbot.physics.sim import CellSim
from bagbot.physics.world import PhysicsWorld
from bagbot.pipeline import EXECUTED, FAILED, Loop
from motion.cell import Cell
from perception.geometry import default_camera
from plugins.actions import ActionSpace
from plugins.errors import BagbotError

sys.path.insert(0, str(Path(__file__).parent))
from gl_check import require_offscreen_gl


@pytest.fixture(scope="module")
def sim() -> CellSim:
    return CellSim(Cell(), default_camera())


def test_the_worlds_model_has_mujocos_auto_reset_off(sim: CellSim) -> None:
    """The compiled model carries the disable flag, so MuJoCo never resets the state by itself."""
    flag = int(mujoco.mjtDisableBit.mjDSBL_AUTORESET)
    assert sim.model.opt.disableflags & flag


def test_a_nan_velocity_raises_naming_the_cloth_vertex_and_nothing_is_reset(
    sim: CellSim,
) -> None:
    """A NaN in one vertex's velocity: PhysicsDivergedError with its dof, body and time; the arm is not teleported."""
    sim.reset()
    sim.step(10)
    dof = sim.bag_dof0 + 3 * 5 + 2  # vertex 5, z
    sim.data.qvel[dof] = np.nan
    with pytest.raises(PhysicsDivergedError) as err:
        sim.step(3)
    e = err.value
    assert isinstance(e, BagbotError)
    assert e.problem.startswith("a bad velocity") and e.index == dof
    assert e.where == "bag_5"
    assert e.time_s == pytest.approx(11 * sim.model.opt.timestep)  # the first bad step
    assert "physics.timestep_s" in str(e) and "bag_5" in str(e)
    # MuJoCo's auto-reset would have zeroed the velocities and put the
    # arm back to the model's qpos0: the bad value is still there
    assert not np.isfinite(sim.data.qvel[dof])
    sim.reset()  # clears MuJoCo's warnings: the next steps are physics again
    sim.step(10)
    assert np.isfinite(sim.data.qpos).all()


def test_a_bad_position_names_the_vertex_its_coordinate_moves(sim: CellSim) -> None:
    """A NaN position: the index is a position coordinate (the cube's free joint has 7, not 6), and the body is that vertex."""
    sim.reset()
    m = sim.model
    body = m.body("bag_7").id
    coordinate = int(m.jnt_qposadr[m.body_jntadr[body]]) + 2  # vertex 7, z
    sim.data.qpos[coordinate] = np.nan
    with pytest.raises(PhysicsDivergedError) as err:
        sim.step(1)
    e = err.value
    assert e.problem.startswith("a bad position") and e.index == coordinate
    assert e.where == "bag_7" and e.index_of == "position coordinate"
    assert f"at position coordinate {coordinate} (bag_7)" in str(e)
    sim.reset()


def test_a_huge_arm_velocity_is_caught_too(sim: CellSim) -> None:
    """Not only NaN: a velocity past MuJoCo's limit (1e10) on an arm joint names that link."""
    sim.reset()
    sim.data.qvel[sim.arm_dof[3]] = 1e12
    with pytest.raises(PhysicsDivergedError) as err:
        sim.step(1)
    assert err.value.where.startswith("lbr_link"), err.value
    sim.reset()


def test_a_nan_command_names_the_actuator(sim: CellSim) -> None:
    """A NaN servo set point: the error names the actuator, not a degree of freedom."""
    sim.reset()
    actuator = int(sim.pos_act[2])
    sim.data.ctrl[actuator] = np.nan
    with pytest.raises(PhysicsDivergedError) as err:
        sim.step(1)
    name = sim.model.actuator(actuator).name
    assert err.value.problem.startswith("a bad actuator command")
    assert err.value.where == f"actuator {name}" and f"at actuator {name};" in str(
        err.value
    )
    sim.reset()


@pytest.mark.slow  # about 40 s: two SCRATCH+DRAG set-ups and executions
def test_the_loop_logs_a_diverged_execution_as_failed_and_the_next_set_up_runs() -> (
    None
):
    """Through the loop: the act is FAILED with the error's message; a new set-up then executes."""
    require_offscreen_gl()
    world = PhysicsWorld(seed=0)
    loop = Loop(RunConfig(), world)
    try:
        loop.prepare()
        world.reset(seed=100, start_step=2)  # the flat bag: SCRATCH+DRAG
        obs = loop.observe()
        space = ActionSpace.for_observation(obs)
        world.sim.data.qvel[world.sim.bag_dof0] = np.inf
        result = loop.act(space.action(0, obs))
        assert result.status == FAILED
        assert "PhysicsDivergedError" in result.message
        assert "unstable" in result.message
        # what the physics saw before it diverged is on record, JSON-ready
        assert result.outcome is not None and "unstable" in result.outcome["message"]
        assert result.outcome["table_contacts"] == []
        json.dumps(result.outcome, allow_nan=False)
        world.reset(seed=100, start_step=2)
        obs = loop.observe()
        statuses = {
            loop.act(space.action(i, obs)).status for i in range(min(3, space.size))
        }
        assert EXECUTED in statuses, statuses
        assert np.isfinite(world.sim.data.qpos).all()
    finally:
        loop.close()


def test_mujocos_warning_is_logged_and_no_log_file_is_written(
    sim: CellSim,
    tmp_path: Path,
    monkeypatch: pytest.MonkeyPatch,
    caplog: pytest.LogCaptureFixture,
) -> None:
    """MuJoCo's own text reaches the project's log; MUJOCO_LOG.TXT never appears in the working folder."""
    monkeypatch.chdir(tmp_path)
    sim.reset()
    sim.data.qvel[sim.arm_dof[0]] = np.nan
    with (
        caplog.at_level("WARNING", logger="bagbot.physics.sim"),
        pytest.raises(PhysicsDivergedError),
    ):
        sim.step(1)
    assert any("MuJoCo: Nan, Inf or huge value" in r.message for r in caplog.records)
    assert not list(tmp_path.iterdir())
    sim.reset()
