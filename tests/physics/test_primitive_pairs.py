"""What each primitive pair is for, shown by the physics: counted tries over random bag poses.

Issue 14, item 5. Every try sets the world up at a seed's random pose, renders
and perceives the frame, picks one of the perceived pose points (the one
nearest a physical landmark of the bag: the tests, not a learner, may look at
the physics), plans the pair with the project's planner and executes it
behind the safety gate (``bagbot.pipeline.Loop.act``), then perceives the
result. The counts are printed (``pytest -s`` or the slow pass's output) and
the comparison the issue states is asserted, never a fixed outcome.

``BAGBOT_PAIR_TRIES`` sets the tries per arm of each comparison (default 6,
seeds 100-105, the counts docs/physics-world.md records; two tries compare
nothing); docs/physics-world.md records larger runs too.
"""

from __future__ import annotations

import os
import sys
from collections.abc import Callable
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("mujoco", reason="the [physics] extra (mujoco) is not installed")

from bagbot.config import RunConfig
from bagbot.physics.truth import Truth
from bagbot.physics.world import PhysicsWorld

sys.path.insert(0, str(Path(__file__).parent))
from gl_check import require_offscreen_gl

from bagbot.pipeline import EXECUTED, Loop
from motion.cell import Cell
from plugins.actions import Action, ActionSpace
from plugins.observation import Observation, PosePoint
from plugins.states import TaskState

TRIES = int(os.environ.get("BAGBOT_PAIR_TRIES", "6"))
#: First seed of the tries (the set-up rate test uses its own).
SEED0 = 100


@dataclass
class Try:
    """One executed try: the status, the perceived state after it and the physics' truth."""

    seed: int
    status: str
    perceived: Observation
    truth: Truth
    welded: int


@pytest.fixture(scope="module")
def loop() -> Loop:
    require_offscreen_gl()
    world = PhysicsWorld(seed=0)
    lp = Loop(RunConfig(), world)
    lp.prepare()
    yield lp
    lp.close()


def nearest(points: tuple[PosePoint, ...], xy_m: tuple[float, float]) -> int:
    """Index of the pose point nearest ``xy_m`` (base frame, m) on the table plane."""
    d = [np.hypot(p.position_m[0] - xy_m[0], p.position_m[1] - xy_m[1]) for p in points]
    return int(np.argmin(d))


Chooser = Callable[[PhysicsWorld, Observation, ActionSpace], list[Action]]


def attempt(loop: Loop, step: int, seed: int, choose: Chooser) -> Try:
    """Set up ``step`` at ``seed``'s pose, run the first chosen action that plans."""
    world = loop.world
    assert isinstance(world, PhysicsWorld)
    world.reset(seed=seed, start_step=step)
    obs = loop.observe()
    space = ActionSpace.for_observation(obs)
    status = "no action"
    for action in choose(world, obs, space):
        result = loop.act(action)
        status = result.status
        if status == EXECUTED:
            break
    welded = sum(world.last_outcome.welded_vertices) if world.last_outcome else 0
    return Try(seed, status, loop.observe(), world.truth(), welded)


def report(capsys: pytest.CaptureFixture[str], name: str, tries: list[Try]) -> None:
    """Print one line per try and the count (shown with -s and in the slow pass log)."""
    with capsys.disabled():
        for t in tries:
            e = t.perceived.extras
            print(
                f"\n  {name} seed {t.seed}: {t.status}, welded {t.welded}, perceived "
                f"{t.perceived.state.label} (A_bag {e.get('bag_area_m2', 0.0):.4f} m2, "
                f"A_o {e.get('opening_area_m2', 0.0) * 1e4:.1f} cm2), physics "
                f"{t.truth.to_dict()}",
                end="",
            )


def counted(tries: list[Try], ok: Callable[[Try], bool]) -> int:
    return sum(1 for t in tries if t.status == EXECUTED and ok(t))


# ---------------------------------------------------------------- s0: GRASP + LIFT


def lift_at(landmarks: Callable[[PhysicsWorld], list[tuple[float, float]]]) -> Chooser:
    """GRASP at the grid point nearest each landmark in turn, LIFT to the top height."""

    def choose(
        world: PhysicsWorld, obs: Observation, space: ActionSpace
    ) -> list[Action]:
        top = space.n_complementary - 1  # the highest lift: the bag hangs free
        idx = [nearest(obs.primary_points, xy) for xy in landmarks(world)]
        return [space.action(space.index(i, top), obs) for i in dict.fromkeys(idx)]

    return choose


def seam_corners(world: PhysicsWorld) -> list[tuple[float, float]]:
    """The folded bag's single-thickness corners (the bottom seam's), farther from the base first."""
    mesh = world.sim.bag
    assert mesh is not None
    w, length = mesh.width_m / 2, mesh.length_m / 2
    corners = [world.bag_point_m(u, -length) for u in (-w, w)]
    return sorted(corners, key=lambda xy: -np.hypot(*xy))


def fold_middle(world: PhysicsWorld) -> list[tuple[float, float]]:
    """The middle of the fold line (four layers: the bag hangs from it doubled)."""
    return [world.bag_point_m(0.0, world.pose["fold_v_m"])]


@pytest.mark.slow
@pytest.mark.xfail(
    raises=AssertionError,
    strict=False,
    reason="not shown by this physics: at 6 tries per arm (seeds 100-105) the seam corner "
    "gave A_bag > A_th 1/6 and the fold 0/6 on the 0.5 m deep table (2/6 and 1/6 on the "
    "4 cm one that let cloth through), from 0.10 m 2/6 and 2/6, and the folded stack's "
    "centre 3/6: a limp bag released in the air lands above A_th about a third of the "
    "time wherever it was held; with air_drag 0.6 1/6 against 2/6, 1.5 2/6 against 1/6, "
    "with bending too 2/6 against 2/6 (so it may xpass; docs/physics-world.md)",
)
def test_grasp_lift_at_a_seam_corner_unfolds_more_often_than_at_the_fold(
    loop: Loop, capsys: pytest.CaptureFixture[str]
) -> None:
    """GRASP+LIFT then drop: above A_th more often from a seam corner than from the fold."""
    seeds = range(SEED0, SEED0 + TRIES)
    good = [attempt(loop, 1, s, lift_at(seam_corners)) for s in seeds]
    bad = [attempt(loop, 1, s, lift_at(fold_middle)) for s in seeds]
    report(capsys, "grasp+lift at a seam corner", good)
    report(capsys, "grasp+lift at the fold", bad)
    a_th = loop.world.profile.area_threshold_m2

    def unfolded(t: Try) -> bool:
        return t.perceived.extras["bag_area_m2"] > a_th

    n_good, n_bad = counted(good, unfolded), counted(bad, unfolded)
    with capsys.disabled():
        print(f"\n  above A_th: seam corner {n_good}/{TRIES}, fold {n_bad}/{TRIES}")
    assert n_good > n_bad


# ---------------------------------------------------------------- s1: SCRATCH + DRAG


def rim_middle(world: PhysicsWorld) -> tuple[float, float]:
    """Where the top panel's rim is now, mid-mouth (base frame, m)."""
    mesh = world.sim.bag
    assert mesh is not None
    rim = [v for v in mesh.mouth_top if mesh.top[v]]
    p = world.sim.bag_positions()[rim]
    return (float(p[:, 0].mean()), float(p[:, 1].mean()))


def scratch_rim(both_layers: bool) -> Chooser:
    """SCRATCH at the edge point nearest the rim's middle, DRAG straight inward (shallowest).

    ``both_layers`` takes the same point down to the table (the fingertips to
    the contact floor), so the pinch holds both panels.
    """

    def choose(
        world: PhysicsWorld, obs: Observation, space: ActionSpace
    ) -> list[Action]:
        i = nearest(obs.primary_points, rim_middle(world))
        feats = space.layout_features()
        names = ActionSpace.feature_names()
        depth, lateral = names.index("drag_depth"), names.index("drag_lateral")
        straight = [
            j
            for j in range(space.n_complementary)
            if feats[space.index(i, j), lateral] == 0.0
        ]
        j = min(straight, key=lambda j: feats[space.index(i, j), depth])
        action = space.action(space.index(i, j), obs)
        if both_layers:
            p = action.primary_point
            assert p is not None and p.position_m is not None
            low = (p.position_m[0], p.position_m[1], world.table_z_m)
            action = replace(action, primary_point=PosePoint(p.pixel_uv, low, p.label))
        return [action]

    return choose


@pytest.mark.slow
def test_scratch_drag_of_the_top_layer_opens_the_mouth_and_of_both_layers_not(
    loop: Loop, capsys: pytest.CaptureFixture[str]
) -> None:
    """SCRATCH+DRAG at the rim: above A_oth more often pinching the top layer than both."""
    seeds = range(SEED0, SEED0 + TRIES)
    top = [attempt(loop, 2, s, scratch_rim(False)) for s in seeds]
    both = [attempt(loop, 2, s, scratch_rim(True)) for s in seeds]
    report(capsys, "scratch+drag, top layer", top)
    report(capsys, "scratch+drag, both layers", both)

    def opened(t: Try) -> bool:
        return t.perceived.state in (TaskState.OPENED, TaskState.OBJECT_IN_OPENING)

    n_top, n_both = counted(top, opened), counted(both, opened)
    with capsys.disabled():
        print(f"\n  opened: top layer {n_top}/{TRIES}, both layers {n_both}/{TRIES}")
    assert n_top > n_both


# ---------------------------------------------------------------- s2: PICK + PLACE


def place_in_mouth(
    world: PhysicsWorld, obs: Observation, space: ActionSpace
) -> list[Action]:
    """PICK the cube, PLACE at the placing point nearest the mouth's centre."""
    if space.n_primary == 0:  # the cube was not seen: nothing to pick
        return []
    j = nearest(obs.complementary_points, world.mouth_centre_m()[:2])
    return [space.action(space.index(0, j), obs)]


@pytest.mark.slow
@pytest.mark.xfail(
    strict=True,
    reason="PICK seldom holds the 5 cm cube on the default cell: PICK is a free move, so "
    "its floor (the TCP 5.25 cm above the table at the 3 cm table margin) puts the "
    "fingertip spheres' centres 2.5 mm above the cube's top and the squeeze mostly rides "
    "over its top edges: 2 of 6 inside (seeds 101, 102) on the 0.5 m deep table, 0 of 6 "
    "on the 4 cm one; on a cell with a 2 cm margin 3 of 6 (the next test; "
    "docs/physics-world.md, 'What each pair is for')",
)
def test_pick_place_into_the_open_mouth_leaves_the_cube_inside(
    loop: Loop, capsys: pytest.CaptureFixture[str]
) -> None:
    """PICK+PLACE into the open mouth on the default cell: the cube ends inside the mouth in most tries."""
    assert 2 * placed_inside(loop, capsys, "default cell") > TRIES


def placed_inside(loop: Loop, capsys: pytest.CaptureFixture[str], cell: str) -> int:
    """PICK+PLACE into the mouth at each seed; the tries whose cube ends inside (printed)."""
    tries = [attempt(loop, 3, s, place_in_mouth) for s in range(SEED0, SEED0 + TRIES)]
    report(capsys, f"pick+place into the mouth, {cell}", tries)
    n = counted(tries, lambda t: t.truth.cube_in_opening)
    with capsys.disabled():
        print(f"\n  cube inside ({cell}): {n}/{TRIES}")
    return n


#: A cell whose table margin lets PICK's fingertips close below the 5 cm cube's
#: top: the free floor drops by 1 cm, the fingertip centres to 1 cm under it.
LOW_MARGIN_M = 0.02


@pytest.fixture(scope="module")
def low_margin_loop() -> Loop:
    require_offscreen_gl()
    world = PhysicsWorld(seed=0, cell=Cell(table_margin_m=LOW_MARGIN_M))
    lp = Loop(RunConfig(), world)
    lp.prepare()
    yield lp
    lp.close()


@pytest.mark.slow
@pytest.mark.xfail(
    raises=AssertionError,
    strict=False,
    reason="half, not most: on a 2 cm table margin the cube ended inside 3 of 6 tries "
    "(seeds 100, 102, 105) on the 0.5 m deep table, 4 of 6 on the 4 cm one that let "
    "cloth through (docs/physics-world.md, 'What each pair is for')",
)
def test_pick_place_on_a_cell_that_reaches_below_the_cubes_top_leaves_it_inside(
    low_margin_loop: Loop, capsys: pytest.CaptureFixture[str]
) -> None:
    """PICK+PLACE on a 2 cm table margin: the cube ends inside the open mouth in most tries."""
    assert 2 * placed_inside(low_margin_loop, capsys, "2 cm margin") > TRIES


# ---------------------------------------------------------------- s3: CLOSE + CARRY


def close_rim(
    world: PhysicsWorld, obs: Observation, space: ActionSpace
) -> list[Action]:
    """CLOSE at the grid point nearest the top panel's rim, then CARRY."""
    i = nearest(obs.primary_points, rim_middle(world))
    return [space.action(space.index(i, 0), obs)]


@pytest.mark.slow
@pytest.mark.xfail(
    raises=AssertionError,
    strict=False,
    reason="not shown by this physics: 0 of 6 tries (seeds 100-105) carried the cube on "
    "the 0.5 m deep table: four times the bag rose without it (s5), twice part of the "
    "bag stayed on the table (s0); 0 of 6 on the 4 cm table too, and closing at a "
    "raised end of the top rim did no better, 0 of 6 (docs/physics-world.md)",
)
def test_close_carry_lifts_the_bag_with_the_cube_off_the_table(
    loop: Loop, capsys: pytest.CaptureFixture[str]
) -> None:
    """CLOSE+CARRY at the rim: bag and cube off the table (the physics' s4) in half the tries."""
    # judged by the physics: the camera still sees the carried bag hanging at
    # the carry pose over the table, so perception reads s0 (printed, reported)
    tries = [attempt(loop, 4, s, close_rim) for s in range(SEED0, SEED0 + TRIES)]
    report(capsys, "close+carry at the rim", tries)
    n = counted(tries, lambda t: t.truth.state is TaskState.SUCCESS)
    with capsys.disabled():
        print(f"\n  carried with the cube: {n}/{TRIES}")
    assert 2 * n >= TRIES


# ---------------------------------------------------------------- set-ups


@pytest.mark.slow
@pytest.mark.parametrize(
    ("step", "expected"),
    [(3, TaskState.OPENED), (4, TaskState.OBJECT_IN_OPENING)],
)
def test_the_opened_set_ups_are_perceived_as_their_states(
    loop: Loop, capsys: pytest.CaptureFixture[str], step: int, expected: TaskState
) -> None:
    """Steps 3 and 4 set up at two random poses: perceived and simulated s2 / s3 each time."""
    world = loop.world
    assert isinstance(world, PhysicsWorld)
    got = []
    for seed in (10, 11):
        world.reset(seed=seed, start_step=step)
        got.append((loop.observe().state, world.truth().state))
    with capsys.disabled():
        print(
            f"\n  set-up {step}: (perceived, physics) {[(a.label, b.label) for a, b in got]}"
        )
    assert got == [(expected, expected)] * 2
