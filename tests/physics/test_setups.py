"""The made set-ups' placement arithmetic: a yaw turns positions and the cube's orientation alike."""

from __future__ import annotations

import math

import numpy as np
from hypothesis import given
from hypothesis import strategies as st

from bagbot.physics.setups import turned_quaternion, yaw_matrix


def _matrix(q: np.ndarray) -> np.ndarray:
    """(3, 3) rotation of the unit quaternion (w, x, y, z)."""
    w, x, y, z = q
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
        ]
    )


def test_an_upright_cube_turned_is_the_yaws_quaternion() -> None:
    """Upright (1, 0, 0, 0) turned by 90 degrees: (cos 45, 0, 0, sin 45)."""
    q = turned_quaternion(np.array([1.0, 0.0, 0.0, 0.0]), math.pi / 2)
    assert np.allclose(q, [math.sqrt(0.5), 0.0, 0.0, math.sqrt(0.5)])


angles = st.floats(-math.pi, math.pi, allow_nan=False)


@given(yaw=angles, a=angles, b=angles, c=angles)
def test_a_turned_orientation_is_the_yaw_matrix_times_the_orientation(
    yaw: float, a: float, b: float, c: float
) -> None:
    """For any orientation and yaw: R(turned q) = R_z(yaw) R(q), and q stays a unit quaternion."""
    # any orientation: yaw-pitch-roll angles to a quaternion via half angles
    q = np.array(
        [
            math.cos(a / 2) * math.cos(b / 2) * math.cos(c / 2)
            + math.sin(a / 2) * math.sin(b / 2) * math.sin(c / 2),
            math.sin(a / 2) * math.cos(b / 2) * math.cos(c / 2)
            - math.cos(a / 2) * math.sin(b / 2) * math.sin(c / 2),
            math.cos(a / 2) * math.sin(b / 2) * math.cos(c / 2)
            + math.sin(a / 2) * math.cos(b / 2) * math.sin(c / 2),
            math.cos(a / 2) * math.cos(b / 2) * math.sin(c / 2)
            - math.sin(a / 2) * math.sin(b / 2) * math.cos(c / 2),
        ]
    )
    turned = turned_quaternion(q, yaw)
    assert np.isclose(np.linalg.norm(turned), 1.0)
    assert np.allclose(_matrix(turned), yaw_matrix(yaw) @ _matrix(q), atol=1e-9)


def test_placing_the_cube_of_a_set_up_without_one_is_named() -> None:
    """Step 3's set-up carries no cube: place_cube refuses it by name before touching the world."""
    import pytest

    from bagbot.physics.setups import MadeSetUp, place_cube
    from plugins.errors import InvalidValueError

    bare = MadeSetUp(np.zeros((4, 3)), np.zeros((4, 3)))
    with pytest.raises(InvalidValueError, match="step 4's set-up"):
        place_cube(None, bare, np.zeros(2), 0.0)  # type: ignore[arg-type]


@given(
    lo=st.floats(0.0, 0.08, allow_nan=False),
    width=st.floats(0.0, 0.08, allow_nan=False),
    levels=st.integers(1, 50),
)
def test_fold_levels_are_even_over_the_range_and_one_is_its_middle(
    lo: float, width: float, levels: int
) -> None:
    """fold_levels_m: n lines from the range's low end to its high end, evenly; one line is the middle."""
    from bagbot.physics.setups import fold_levels_m

    hi = lo + width
    got = fold_levels_m((lo, hi), levels)
    assert got.shape == (levels,)
    if levels == 1:
        assert np.isclose(got[0], (lo + hi) / 2)
    else:
        assert np.isclose(got[0], lo) and np.isclose(got[-1], hi)
        assert np.allclose(np.diff(got), width / (levels - 1))


def test_no_fold_level_is_refused_by_name() -> None:
    """fold_levels_m(levels=0) names the value and what is expected."""
    import pytest

    from bagbot.physics.setups import fold_levels_m
    from plugins.errors import InvalidValueError

    with pytest.raises(InvalidValueError, match="levels"):
        fold_levels_m((0.02, 0.06), 0)
