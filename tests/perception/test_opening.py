"""Opening area: the polygon method and Algorithm 2 on hand-computed cases."""

import cv2
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from perception.opening import (
    opening_area,
    opening_area_paper,
    opening_area_polygon,
    order_by_angle,
    shoelace_area,
)
from plugins.errors import InvalidValueError

SQUARE = [(0, 0), (2, 0), (2, 2), (0, 2)]
NOTCHED = [(0, 0), (4, 0), (4, 3), (0, 3), (2, 1)]  # rectangle 4x3 + an inner point


@pytest.mark.parametrize("method", ["polygon", "paper"])
@pytest.mark.parametrize("points", [[], [(1, 1)], [(0, 0), (5, 5)]])
def test_fewer_than_three_points_is_zero(method, points):
    """Fewer than 3 centroids give A_o = 0 with both methods."""
    assert opening_area(np.array(points, float).reshape(-1, 2), method) == 0.0


@pytest.mark.parametrize("method", ["polygon", "paper"])
def test_collinear_points_are_zero(method):
    """Collinear centroids enclose nothing."""
    assert (
        opening_area(np.array([(0, 0), (1, 0), (2, 0), (3, 0)], float), method) == 0.0
    )
    assert opening_area(np.array([(0, 0), (1, 1), (3, 3)], float), method) == 0.0


def test_polygon_square_and_order_independence():
    """The polygon method gives the square's area whatever the input order."""
    assert opening_area_polygon(np.array(SQUARE, float)) == pytest.approx(4.0)
    shuffled = np.array([SQUARE[2], SQUARE[0], SQUARE[3], SQUARE[1]], float)
    assert opening_area_polygon(shuffled) == pytest.approx(4.0)


def test_polygon_notched_rectangle():
    """Rectangle 4x3 (12) minus the notch triangle (0,0)-(2,1)-(4,0) (2) = 10."""
    assert opening_area_polygon(np.array(NOTCHED, float)) == pytest.approx(10.0)


def test_polygon_duplicates_do_not_change_the_area():
    """A duplicated centroid adds a zero-length edge only."""
    pts = np.array([*SQUARE, SQUARE[0], SQUARE[2]], float)
    assert opening_area_polygon(pts) == pytest.approx(4.0)


def test_paper_square_counts_two_triangles():
    """Algorithm 2 on a square of side 2: N - 2 = 2 triangles of area 1 each (by hand)."""
    assert opening_area_paper(np.array(SQUARE, float)) == pytest.approx(2.0)


def test_paper_notched_rectangle_by_hand():
    """Algorithm 2 on NOTCHED: triangles 0.4 (centre, E, A), 3 (c, A, D), 3 (c, B, C)."""
    assert opening_area_paper(np.array(NOTCHED, float)) == pytest.approx(6.4)


def test_paper_duplicates_by_hand():
    """Square + duplicate of (0,0): 0 (dup) + 0.8 + 1.2 = 2.0, worked out by hand."""
    pts = np.array([*SQUARE, (0, 0)], float)
    assert opening_area_paper(pts) == pytest.approx(2.0)


def test_unknown_method_and_bad_points():
    """An unknown method or malformed points raise InvalidValueError."""
    with pytest.raises(InvalidValueError, match="opening_method"):
        opening_area(np.array(SQUARE, float), "hull")
    with pytest.raises(InvalidValueError, match="points_px"):
        opening_area(np.array([[np.nan, 0], [1, 1], [2, 0]]))
    with pytest.raises(InvalidValueError):
        opening_area(np.zeros((3, 3)))


def test_order_by_angle_and_shoelace():
    """Angle order makes a simple polygon; shoelace needs 3 vertices."""
    ordered = order_by_angle(np.array([(1, 0), (-1, 0), (0, 1), (0, -1)], float))
    assert shoelace_area(ordered) == pytest.approx(2.0)
    assert shoelace_area(np.array([(0, 0), (1, 1)], float)) == 0.0


@settings(max_examples=60, deadline=None)
@given(
    n=st.integers(3, 12),
    a=st.floats(5, 200),
    b=st.floats(5, 200),
    seed=st.integers(0, 10_000),
)
def test_polygon_of_convex_points_matches_the_ellipse_polygon(n, a, b, seed):
    """Points on an ellipse, in any order: area = the ordered polygon's shoelace area."""
    t = np.linspace(0, 2 * np.pi, n, endpoint=False)
    pts = np.column_stack([300 + a * np.cos(t), 200 + b * np.sin(t)])
    expected = shoelace_area(pts)
    shuffled = np.random.default_rng(seed).permutation(pts)
    assert opening_area_polygon(shuffled) == pytest.approx(expected, rel=1e-9)
    # Algorithm 2's triangles may overlap; it is only bounded by n - 2 triangles
    # of the centre and two points, each at most half the bounding box's area.
    paper = opening_area_paper(shuffled)
    assert 0.0 <= paper <= (n - 2) * (2 * a) * (2 * b) / 2


# Integer pixel coordinates keep the centre exact, so ties in angle (duplicates,
# points on one ray from the centre) are broken the same way in every order.
pixel_points = st.lists(
    st.tuples(st.integers(0, 640), st.integers(0, 480)), min_size=0, max_size=15
)


@settings(max_examples=200, deadline=None)
@given(points=pixel_points, data=st.data())
def test_polygon_area_invariants(points, data):
    """Polygon A_o ignores point order and translation, is 0 below 3 points, and fits in the hull."""
    pts = np.array(points, float).reshape(-1, 2)
    area = opening_area_polygon(pts)
    order = data.draw(st.permutations(range(len(pts))))
    assert opening_area_polygon(pts[list(order)]) == area
    shift = np.array(
        [data.draw(st.integers(-300, 300)), data.draw(st.integers(-300, 300))]
    )
    assert opening_area_polygon(pts + shift) == pytest.approx(area, rel=1e-9, abs=1e-6)
    assert opening_area_polygon(2 * pts) == pytest.approx(4 * area, rel=1e-9, abs=1e-6)
    if len(pts) < 3:
        assert area == 0.0
    else:
        hull = cv2.contourArea(cv2.convexHull(pts.astype(np.float32)))
        assert 0.0 <= area <= hull + 1e-6


@settings(max_examples=100, deadline=None)
@given(n=st.integers(3, 12), cx=st.floats(100, 500), cy=st.floats(100, 400))
def test_convex_polygon_area_equals_the_hull(n, cx, cy):
    """Points of a convex polygon, in any order, give exactly its (hull) area."""
    t = np.linspace(0, 2 * np.pi, n, endpoint=False) + 0.1
    pts = np.column_stack([cx + 80 * np.cos(t), cy + 40 * np.sin(t)])
    hull = cv2.contourArea(cv2.convexHull(pts.astype(np.float32)))
    reversed_order = pts[::-1]
    assert opening_area_polygon(reversed_order) == pytest.approx(hull, rel=1e-4)
