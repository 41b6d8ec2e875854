"""The perceiver on frames drawn by hand with cv2 calls: each state and the added rules."""

import cv2
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from perception.frames import RGBDFrame
from perception.geometry import default_camera
from perception.pipeline import Perceiver
from plugins.actions import DEFAULT_ACTION_SIZES
from plugins.states import TaskState as S


def draw_by_hand(case: str) -> np.ndarray:
    """A 640x480 frame drawn with plain cv2 calls (colours unlike the renderer's)."""
    img = np.zeros((480, 640, 3), np.uint8)
    img[:] = (12, 10, 14)  # a not-quite-black table
    bag = np.array(
        [[220, 140], [420, 150], [410, 340], [215, 330]], np.int32
    )  # ~38 000 px
    if case in ("s0", "small-bag-with-opening"):
        bag = np.array(
            [[250, 200], [400, 205], [395, 300], [248, 295]], np.int32
        )  # ~14 000 px
    if case not in ("s4", "s5", "labels-without-bag"):
        cv2.fillPoly(img, [bag], (235, 238, 240))
    green = (40, 220, 120)
    mouth = {
        "s1": (318, 175, 75, 0.4),  # a 0.4 px gape: A_o ~ 125 px
        "s2": (318, 190, 75, 30),
        "s3": (318, 190, 75, 30),
    }
    mouth |= {
        "small-bag-with-opening": (322, 235, 45, 20),
        "labels-without-bag": (318, 190, 75, 30),
    }
    if case in mouth:
        cu, cv, a, b = mouth[case]
        if b > 5 and case != "labels-without-bag":
            cv2.ellipse(img, (cu, cv), (a - 8, b - 8), 0, 0, 360, (120, 120, 125), -1)
        # Odd count, phase pi/7: no two labels share an across-mouth position.
        for t in np.linspace(0, 2 * np.pi, 7, endpoint=False) + np.pi / 7:
            centre = (
                round((cu + a * np.sin(t)) * 16),
                round((cv + b * np.cos(t)) * 16),
            )
            cv2.circle(
                img, centre, 5 * 16, green, -1, cv2.LINE_8, 4
            )  # 4 sub-pixel bits
    if case == "s3":
        cv2.rectangle(img, (306, 178), (330, 202), (30, 30, 220), -1)
    elif case != "s4":
        cv2.rectangle(img, (520, 60), (550, 90), (30, 30, 220), -1)
    return img


HAND_DRAWN = [
    ("s0", S.FOLDED, "eq1-s0"),
    ("s1", S.EXPANDED, "eq1-s1"),
    ("s2", S.OPENED, "eq1-s2"),
    ("s3", S.OBJECT_IN_OPENING, "eq1-s3"),
    ("s4", S.SUCCESS, "eq1-s4"),
    ("s5", S.FAILURE, "eq1-s5"),
    ("large-bag-no-opening", S.FOLDED, "large-bag-no-opening"),
    ("small-bag-with-opening", S.FOLDED, "small-bag-with-opening"),
    ("labels-without-bag", S.FOLDED, "labels-without-bag"),
]


@pytest.mark.parametrize(("case", "state", "rule"), HAND_DRAWN)
def test_hand_drawn_frames(case, state, rule):
    """Frames drawn with cv2 calls classify as drawn, colour only (pixel points)."""
    obs = Perceiver().perceive(RGBDFrame(draw_by_hand(case)))
    assert (obs.state, obs.extras["rule"]) == (state, rule), obs.reason
    if case == "s3":
        assert obs.object_point.pixel_uv == pytest.approx((318, 190), abs=1.0)
    elif case != "s4":
        assert obs.object_point.pixel_uv == pytest.approx((535, 75), abs=1.0)


@settings(max_examples=60, deadline=None)
@given(
    bags=st.lists(
        st.lists(
            st.tuples(st.integers(0, 639), st.integers(0, 479)), min_size=3, max_size=7
        ),
        max_size=2,
    ),
    labels=st.lists(
        st.tuples(st.integers(0, 639), st.integers(0, 479), st.integers(2, 14)),
        max_size=9,
    ),
    cubes=st.lists(
        st.tuples(st.integers(0, 639), st.integers(0, 479), st.integers(3, 40)),
        max_size=2,
    ),
    holes=st.floats(0.0, 0.9),
    seed=st.integers(0, 2**16),
)
def test_any_drawn_frame_classifies_with_fixed_point_counts(
    bags, labels, cubes, holes, seed
):
    """Random bags, labels and cubes: a state and reason, and P/D counts of DEFAULT_ACTION_SIZES."""
    img = np.zeros((480, 640, 3), np.uint8)
    for pts in bags:
        cv2.fillPoly(img, [np.array(pts, np.int32)], (240, 240, 240))
    for u, v, r in labels:
        cv2.circle(img, (u, v), r, (40, 220, 120), -1)
    for u, v, side in cubes:
        cv2.rectangle(img, (u, v), (u + side, v + side), (30, 30, 220), -1)
    rng = np.random.default_rng(seed)
    depth = rng.uniform(0.9, 1.2, (480, 640)).astype(np.float32)
    depth[rng.random((480, 640)) < holes] = 0.0  # scattered holes, not whole windows
    camera = default_camera()
    obs = Perceiver(camera=camera).perceive(RGBDFrame(img, depth, camera.intrinsics))
    assert obs.reason.startswith(obs.state.label)
    counts = (len(obs.primary_points), len(obs.complementary_points))
    if obs.state.is_terminal:
        assert counts == (0, 0)
    elif obs.state == S.OPENED and obs.object_point is None:
        assert counts == (0, DEFAULT_ACTION_SIZES[S.OPENED][1])
    else:
        assert counts == DEFAULT_ACTION_SIZES[obs.state]
        assert all(p.position_m is not None for p in obs.primary_points)
