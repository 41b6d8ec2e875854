"""docs/adding-a-driver.md, followed: its loopback driver, registered through the hook, driven through the gate.

The test takes the page's two code blocks (the stand-in robot and the driver
module) as they are written, so a page that no longer works fails here.
"""

from __future__ import annotations

import dataclasses
import importlib
import re
from pathlib import Path

import numpy as np
import pytest

from bagbot.cell_config import RealCellConfig
from bagbot.real_driver import create_gated_driver
from bagbot.registry import BUILTIN_PLUGINS, default_plugins
from motion.errors import PlanNotCheckedError, StartPoseMismatchError
from motion.planner import Planner
from plugins.errors import ConfigError, PluginError
from plugins.manager import load_plugins

PAGE = Path(__file__).resolve().parents[2] / "docs" / "adding-a-driver.md"
BLOCK = re.compile(r"```python file=(\S+)\n(.*?)```", re.S)


@pytest.fixture(scope="module")
def page_modules(tmp_path_factory):
    """The page's code blocks written out as modules and imported."""
    folder = tmp_path_factory.mktemp("adding_a_driver")
    blocks = dict(BLOCK.findall(PAGE.read_text(encoding="utf-8")))
    assert set(blocks) == {"loopback_peer.py", "loopback_arm.py"}
    for name, code in blocks.items():
        (folder / name).write_text(code, encoding="utf-8")
    import sys

    sys.path.insert(0, str(folder))
    try:
        yield (
            importlib.import_module("loopback_peer"),
            importlib.import_module("loopback_arm"),
        )
    finally:
        sys.path.remove(str(folder))
        sys.modules.pop("loopback_peer", None)
        sys.modules.pop("loopback_arm", None)


@pytest.fixture(scope="module")
def grasp_plan():
    """A certified grasp+lift on the default cell, and the planner's start pose."""
    planner = Planner()
    plan = planner.plan_primitive(
        "grasp", (0.55, 0.0, 0.02), height_m=0.25, complementary="lift"
    )
    return plan, planner.start_q


@pytest.fixture
def arm(page_modules, grasp_plan):
    """The page's driver from a plugin set that registered it, behind the gate, on a fresh peer."""
    peer_module, arm_module = page_modules
    peer = peer_module.LoopbackPeer(grasp_plan[1]).start()
    plugins = load_plugins(
        BUILTIN_PLUGINS, autoload=False, extra=[("loopback-arm", arm_module)]
    )
    gated = create_gated_driver(
        plugins, "loopback-arm", RealCellConfig(), host="127.0.0.1", port=peer.port
    )
    gated.connect()
    yield gated, peer
    gated.close()
    peer.stop()


def test_the_page_driver_runs_a_certified_plan_through_the_gate(arm, grasp_plan):
    """The gate admits the grasp+lift; the peer gets every segment; TCP events come from its joints."""
    gated, peer = arm
    plan, _ = grasp_plan
    result = gated.execute(plan)
    assert result.success and gated.gate.admitted == 1
    assert len(peer.runs) == len(plan.segments)
    assert [(p, n) for p, n, _ in result.tcp_events_m] == [
        (s.primitive.value, s.name) for s in plan.segments
    ]
    for (_, _, got), (_, _, claimed) in zip(
        result.tcp_events_m, result.planned_tcp_events_m, strict=True
    ):
        assert np.linalg.norm(np.subtract(got, claimed)) < 2e-3
    assert result.gripper_log  # the plan's open/close events, run between segments


def test_the_gate_refuses_before_the_page_driver_sees_anything(arm, grasp_plan):
    """An uncertified plan and a start 0.1 rad off the measured joints are refused; the peer runs nothing."""
    gated, peer = arm
    plan, start = grasp_plan
    with pytest.raises(PlanNotCheckedError):
        gated.execute(dataclasses.replace(plan, checked=False))
    peer.q = np.asarray(start, dtype=float) + np.array([0, 0, 0, 0.1, 0, 0, 0])
    with pytest.raises(StartPoseMismatchError):
        gated.execute(plan)
    assert peer.runs == [] and gated.gate.refused == 2


def test_an_option_the_page_factory_does_not_take_is_refused(page_modules):
    """A [driver] option the factory has no parameter for is a ConfigError naming it."""
    _, arm_module = page_modules
    plugins = load_plugins(
        BUILTIN_PLUGINS, autoload=False, extra=[("loopback-arm", arm_module)]
    )
    cfg = RealCellConfig(driver={"speed": 2.0})
    with pytest.raises(ConfigError, match="speed"):
        create_gated_driver(plugins, "loopback-arm", cfg, host="127.0.0.1", port=1)


def test_a_lazy_built_in_factory_names_an_option_it_does_not_take():
    """The built-in dry-run driver, registered lazily: an unknown option is named with the valid ones."""
    plugins = default_plugins()
    with pytest.raises(PluginError) as info:
        plugins.drivers.create("dry-run", host="127.0.0.1")
    message = str(info.value)
    assert "driver 'dry-run' does not take the option(s) host" in message
    assert "start_q" in message and "TypeError" not in message
    assert "unexpected keyword" not in message
