"""ActionSpace index <-> pair mapping, defaults, observations and bad input."""

import math

import pytest
from hypothesis import given
from hypothesis import strategies as st

from plugins import (
    DEFAULT_ACTION_SIZES,
    ActionIndexError,
    ActionSpace,
    InvalidValueError,
    Observation,
    PosePoint,
    Primitive,
    TaskState,
    TerminalStateError,
)


def test_default_sizes_match_design():
    """Default per-state sizes: 81, 81, 9 and 81 actions."""
    assert {s: ActionSpace.default(s).size for s in DEFAULT_ACTION_SIZES} == {
        TaskState.FOLDED: 81,
        TaskState.EXPANDED: 81,
        TaskState.OPENED: 9,
        TaskState.OBJECT_IN_OPENING: 81,
    }
    assert ActionSpace.default("s2").n_primary == 1


@given(st.integers(1, 20), st.integers(1, 20), st.data())
def test_index_pair_roundtrip(n_p, n_c, data):
    """index(pair(k)) == k for every k in the space."""
    space = ActionSpace(TaskState.EXPANDED, n_p, n_c)
    k = data.draw(st.integers(0, space.size - 1))
    i, j = space.pair(k)
    assert 0 <= i < n_p and 0 <= j < n_c
    assert space.index(i, j) == k


@pytest.mark.parametrize("bad", [-1, 81, 1.5, "3", None, True, math.nan])
def test_bad_index_rejected(bad):
    """Out-of-range or non-integer indices raise ActionIndexError."""
    with pytest.raises(ActionIndexError) as info:
        ActionSpace.default("s0").pair(bad)
    assert info.value.size == 81


@pytest.mark.parametrize("state", ["s4", "s5"])
def test_terminal_space_rejected(state):
    """No action space exists in s4 or s5."""
    with pytest.raises(TerminalStateError):
        ActionSpace.default(state)


@pytest.mark.parametrize("n", [0, -3, 2.5])
def test_bad_sizes_rejected(n):
    """Sizes must be integers >= 1."""
    with pytest.raises(InvalidValueError):
        ActionSpace(TaskState.FOLDED, n, 3)


def test_action_from_observation_carries_points():
    """An action built against an observation picks P_s[i] and D_s[j]."""
    prim = [PosePoint((i, 0), (0.1 * i, 0.0, 0.0)) for i in range(3)]
    comp = [PosePoint((0, j), (0.0, 0.1 * j, 0.0)) for j in range(2)]
    obs = Observation(TaskState.FOLDED, 30000, 0, 0, prim, comp, reason="test")
    space = ActionSpace.for_observation(obs)
    action = space.action(5, obs)
    assert (action.i, action.j) == (2, 1)
    assert action.primary is Primitive.GRASP
    assert action.primary_point == prim[2]
    assert action.complementary_point == comp[1]
    assert action.to_dict()["primary_point"]["base_m"] == [0.2, 0.0, 0.0]
    with pytest.raises(InvalidValueError):
        ActionSpace.default("s0").action(0, obs)


@pytest.mark.parametrize("xyz", [(math.nan, 0, 0), (0, math.inf, 0), (1, 2)])
def test_pose_point_rejects_nonfinite(xyz):
    """PosePoint refuses NaN, inf and wrong lengths."""
    with pytest.raises(InvalidValueError):
        PosePoint((1.0, 2.0), xyz)


def test_observation_rejects_negative_area():
    """Areas must be finite and non-negative."""
    with pytest.raises(InvalidValueError) as info:
        Observation(TaskState.FOLDED, bag_area_px=-1)
    assert info.value.name == "bag_area_px"
