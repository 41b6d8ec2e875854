"""The perceiver on rendered and hand-drawn frames: every state and added rule."""

from dataclasses import replace

import cv2
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from perception import synthetic
from perception.errors import DepthHoleError, FrameSizeMismatchError, NoBagInViewError
from perception.frames import RGBDFrame
from perception.geometry import CameraIntrinsics, default_camera
from perception.pipeline import DEFAULT_LIFT_HEIGHTS_M, Perceiver, PerceptionSettings
from perception.profiles import BAG2
from perception.render import Scene, render_scene
from perception.segmentation import SegmentationSettings
from plugins.actions import DEFAULT_ACTION_SIZES, ActionSpace
from plugins.errors import ConfigError, InvalidValueError
from plugins.states import TaskState as S

CAM = default_camera()
PERCEIVER = Perceiver(camera=CAM)


def perceive(scene, perceiver=PERCEIVER, **kw):
    return perceiver.perceive(render_scene(scene, CAM, **kw))


STATE_SCENES = [
    (synthetic.folded_scene, S.FOLDED, "eq1-s0"),
    (synthetic.expanded_scene, S.EXPANDED, "eq1-s1"),
    (synthetic.opened_scene, S.OPENED, "eq1-s2"),
    (synthetic.object_in_opening_scene, S.OBJECT_IN_OPENING, "eq1-s3"),
    (synthetic.success_scene, S.SUCCESS, "eq1-s4"),
    (synthetic.failure_scene, S.FAILURE, "eq1-s5"),
]


@pytest.mark.parametrize(("build", "state", "rule"), STATE_SCENES)
@pytest.mark.parametrize("yaw", [0.0, 0.5])
def test_each_state_on_rendered_frames(build, state, rule, yaw):
    """Each synthetic state scene is classified as that state by Eq. 1, with noise."""
    scene = (
        build(yaw_rad=yaw)
        if build not in (synthetic.success_scene, synthetic.failure_scene)
        else build()
    )
    obs = perceive(scene, noise_std_m=0.002, rng=np.random.default_rng(3))
    assert obs.state == state, obs.reason
    assert obs.extras["rule"] == rule and obs.extras["eq1"]
    assert obs.reason.startswith(state.label)
    if state.is_terminal:
        assert obs.primary_points == () and obs.complementary_points == ()
    else:
        assert (
            len(obs.primary_points),
            len(obs.complementary_points),
        ) == DEFAULT_ACTION_SIZES[state]
        assert ActionSpace.for_observation(obs) == ActionSpace.default(state)


def _on_bag(scene, xy, margin=0.005):
    poly = scene.bag_polygon_m.astype(np.float32).reshape(-1, 1, 2)
    return cv2.pointPolygonTest(poly, (float(xy[0]), float(xy[1])), True) >= -margin


def test_s0_points_grid_on_the_bag_and_lift_heights():
    """P_s0: 9 grid points on the bag top; D_s0: lift poses above the bag centre."""
    scene = synthetic.folded_scene(yaw_rad=0.3)
    obs = perceive(scene)
    for p in obs.primary_points:
        assert p.label == "grid" and _on_bag(scene, p.position_m)
        assert p.position_m[2] == pytest.approx(scene.bag_top_z_m, abs=2e-3)
    assert [p.position_m[2] for p in obs.complementary_points] == pytest.approx(
        DEFAULT_LIFT_HEIGHTS_M
    )
    centre = scene.bag_polygon_m.mean(axis=0)
    for p in obs.complementary_points:
        assert p.label == "lift"
        assert np.allclose(p.position_m[:2], centre, atol=3e-3)


def test_s1_edge_points_and_drag_targets():
    """P_s1 lie along the opening edge (+x); D_s1 rows go across the bag from it."""
    scene = synthetic.expanded_scene()
    obs = perceive(scene)
    edge_x = 0.55 + 0.175
    xs = np.array([p.position_m[0] for p in obs.primary_points])
    ys = np.array([p.position_m[1] for p in obs.primary_points])
    assert np.all(np.abs(xs - (edge_x - 0.05 * 0.35)) < 0.006)
    assert np.ptp(ys) == pytest.approx(0.35 * 8 / 9, abs=0.01)
    drag = np.array([p.position_m for p in obs.complementary_points])
    rows = drag[:, 0].reshape(3, 3)
    assert np.allclose(
        rows.mean(axis=1), [edge_x - 0.175, edge_x - 0.2625, edge_x - 0.35], atol=0.006
    )
    assert all(p.label == "drag" for p in obs.complementary_points)


def test_s2_object_and_placing_points_in_the_opening():
    """P_s2 is the cube (top face); D_s2 are 3x3 points inside the label polygon."""
    scene = synthetic.opened_scene(yaw_rad=-0.3)
    obs = perceive(scene)
    (obj,) = obs.primary_points
    assert obj == obs.object_point and obj.label == "object"
    assert np.allclose(obj.position_m[:2], scene.cube_center_m, atol=3e-3)
    assert obj.position_m[2] == pytest.approx(scene.cube_size_m, abs=2e-3)
    labels = scene.label_points_m
    centre = labels.mean(axis=0)
    order = np.argsort(np.arctan2(*(labels - centre).T[::-1]))
    poly = labels[order].astype(np.float32).reshape(-1, 1, 2)
    for p in obs.complementary_points:
        assert p.label == "place"
        assert cv2.pointPolygonTest(poly, (p.position_m[0], p.position_m[1]), False) > 0


def test_s3_grid_and_carry_pose():
    """P_s3: 81 points on the bag; D_s3: the carry pose above the bag centre."""
    scene = synthetic.object_in_opening_scene()
    obs = perceive(scene)
    assert all(_on_bag(scene, p.position_m) for p in obs.primary_points)
    (carry,) = obs.complementary_points
    assert carry.label == "carry" and carry.position_m[2] == pytest.approx(0.40)
    assert np.allclose(carry.position_m[:2], (0.55, 0.0), atol=3e-3)
    assert obs.extras["cube_in_opening"]


def test_uncovered_large_bag_without_opening():
    """A full-size bag with no labels in view is s0 by the large-bag-no-opening rule."""
    obs = perceive(synthetic.flat_bag_scene(gape_m=None))
    assert (obs.state, obs.extras["rule"]) == (S.FOLDED, "large-bag-no-opening")
    assert len(obs.primary_points) == 9


def test_uncovered_small_bag_with_opening():
    """A folded-size bag showing an open mouth is s0 (unfold first)."""
    obs = perceive(
        synthetic.flat_bag_scene(length_m=0.2, gape_m=0.03, mouth_halfwidth_m=0.08)
    )
    assert obs.opening_area_px > 150
    assert (obs.state, obs.extras["rule"]) == (S.FOLDED, "small-bag-with-opening")


def test_uncovered_object_on_small_bag():
    """The cube lying on a folded bag: s0."""
    obs = perceive(synthetic.folded_scene(cube_center_m=(0.52, 0.05)))
    assert (obs.state, obs.extras["rule"]) == (S.FOLDED, "object-on-small-bag")
    assert obs.object_point is not None


def test_uncovered_object_in_small_opening():
    """The cube in a barely open mouth (A_o <= A_oth): s3 by object-in-small-opening."""
    scene = synthetic.expanded_scene(cube_center_m=None)
    mouth = scene.label_points_m.mean(axis=0)
    scene = replace(
        scene, cube_center_m=(float(mouth[0]), float(mouth[1])), cube_size_m=0.03
    )
    obs = perceive(scene)
    assert 0 < obs.opening_area_px <= 150
    assert (obs.state, obs.extras["rule"]) == (
        S.OBJECT_IN_OPENING,
        "object-in-small-opening",
    )
    assert len(obs.primary_points) == 81


def test_uncovered_object_on_bag_outside_opening():
    """Opened bag, cube on the bag away from the mouth: s2, pick it again."""
    obs = perceive(synthetic.opened_scene(cube_center_m=(0.45, 0.0)))
    assert (obs.state, obs.extras["rule"]) == (
        S.OPENED,
        "object-on-bag-outside-opening",
    )
    assert len(obs.primary_points) == 1


def test_uncovered_object_on_bag_with_small_opening():
    """Expanded bag with the cube on it outside the mouth: s1."""
    obs = perceive(synthetic.expanded_scene(cube_center_m=(0.45, 0.0)))
    assert (obs.state, obs.extras["rule"]) == (
        S.EXPANDED,
        "object-on-bag-small-opening",
    )


@pytest.mark.parametrize("n_labels", [2, 5])
def test_uncovered_labels_without_bag(n_labels):
    """Labels seen without a bag blob: s0 with points around the labels."""
    labels = synthetic.opened_scene().label_points_m[:n_labels]
    obs = perceive(Scene(label_points_m=labels, label_radius_m=0.008))
    assert (obs.state, obs.extras["rule"]) == (S.FOLDED, "labels-without-bag")
    assert len(obs.primary_points) == 9 and len(obs.complementary_points) == 9
    if n_labels >= 3:  # the grid lies within the labels' polygon
        lo, hi = labels.min(axis=0) - 0.005, labels.max(axis=0) + 0.005
        for p in obs.primary_points:
            assert np.all(lo <= p.position_m[:2]) and np.all(p.position_m[:2] <= hi)


def test_occluded_labels_and_hidden_object_still_classify():
    """Three hidden labels still give s2; a hidden object gives s2 with no P point."""
    scene = synthetic.opened_scene()
    few = replace(scene, label_points_m=scene.label_points_m[[0, 2, 3, 5]])
    obs = perceive(few)
    assert obs.state == S.OPENED and obs.extras["n_labels"] == 4
    hidden = perceive(replace(scene, cube_center_m=None))
    assert hidden.state == S.OPENED and hidden.primary_points == ()
    assert "object not visible" in hidden.reason and hidden.object_point is None
    assert len(hidden.complementary_points) == 9
    # No action is possible: the contract refuses a space with no primary point.
    with pytest.raises(InvalidValueError, match="n_primary"):
        ActionSpace.for_observation(hidden)


def test_no_bag_after_a_non_carry_state_is_an_error():
    """Without bag after s0..s2 the perceiver raises; after s3 it reads s4/s5."""
    frame = render_scene(synthetic.failure_scene(), CAM)
    with pytest.raises(NoBagInViewError, match="s1"):
        PERCEIVER.perceive(frame, previous_state=S.EXPANDED)
    assert (
        PERCEIVER.perceive(frame, previous_state=S.OBJECT_IN_OPENING).state == S.FAILURE
    )


def test_pixel_only_without_depth_or_camera():
    """Colour-only frames (or no camera) give pixel points without positions."""
    frame = render_scene(synthetic.opened_scene(), CAM)
    colour_only = RGBDFrame(frame.color_bgr)
    for obs in (PERCEIVER.perceive(colour_only), Perceiver().perceive(frame)):
        assert obs.state == S.OPENED and obs.extras["positions"] == "pixel-only"
        assert all(
            p.position_m is None
            for p in (*obs.primary_points, *obs.complementary_points)
        )


def test_depth_holes_fall_back_to_a_wider_window():
    """A hole larger than the 5 px window under a point uses the 21 px window."""
    frame = render_scene(synthetic.opened_scene(), CAM)
    u, v = (
        round(c) for c in PERCEIVER.perceive(frame).complementary_points[4].pixel_uv
    )
    depth = frame.depth_m.copy()
    depth[v - 4 : v + 5, u - 4 : u + 5] = 0.0
    obs = PERCEIVER.perceive(RGBDFrame(frame.color_bgr, depth, frame.intrinsics))
    assert obs.complementary_points[4].position_m[2] == pytest.approx(0.01, abs=2e-3)
    depth[v - 15 : v + 16, u - 15 : u + 16] = 0.0
    with pytest.raises(DepthHoleError):
        PERCEIVER.perceive(RGBDFrame(frame.color_bgr, depth, frame.intrinsics))


def test_frame_size_must_match_the_camera():
    """A frame of another size than the camera's intrinsics is refused."""
    frame = RGBDFrame(
        np.zeros((240, 320, 3), np.uint8), np.ones((240, 320), np.float32)
    )
    with pytest.raises(FrameSizeMismatchError):
        PERCEIVER.perceive(frame)


def test_frame_intrinsics_override_the_camera():
    """A frame's own intrinsics are used for deprojection (pose from the camera)."""
    scene = synthetic.opened_scene()
    shifted = CameraIntrinsics(640, 480, 615.0, 615.0, 330.0, 240.0)
    cam2 = type(CAM)(shifted, CAM.T_base_camera)
    frame = render_scene(scene, cam2)
    obs = PERCEIVER.perceive(frame)
    assert np.allclose(obs.object_point.position_m[:2], scene.cube_center_m, atol=3e-3)


def test_paper_opening_method_and_profile():
    """method="paper" uses Algorithm 2; Bag 2's thresholds change the state."""
    scene = synthetic.opened_scene()
    paper = Perceiver(PerceptionSettings(opening_method="paper"), camera=CAM)
    a = perceive(scene)
    b = perceive(scene, perceiver=paper)
    assert 0 < b.opening_area_px < a.opening_area_px
    assert b.extras["opening_method"] == "paper"
    folded = synthetic.flat_bag_scene(
        length_m=0.25, width_m=0.35, gape_m=None
    )  # ~24 000 px
    assert perceive(folded).state == S.FOLDED
    assert (
        perceive(folded, perceiver=Perceiver(profile=BAG2, camera=CAM)).extras["rule"]
        == "large-bag-no-opening"
    )


def test_zeta_and_grid_settings():
    """Zeta = 4 gives 16 s0 points; s3_grid = 5 gives 25 s3 points."""
    p = Perceiver(PerceptionSettings(zeta=4, s3_grid=5), camera=CAM)
    assert len(perceive(synthetic.folded_scene(), perceiver=p).primary_points) == 16
    assert (
        len(perceive(synthetic.object_in_opening_scene(), perceiver=p).primary_points)
        == 25
    )


def test_action_sizes_follow_the_settings():
    """action_sizes() is DEFAULT_ACTION_SIZES by default and what frames yield otherwise."""
    assert PerceptionSettings().action_sizes() == DEFAULT_ACTION_SIZES
    settings = PerceptionSettings(
        zeta=2,
        lift_heights_m=(0.1, 0.2, 0.3),
        edge_points=5,
        drag_lateral_fracs=(0.0,),
        place_grid=2,
        s3_grid=4,
    )
    sizes = settings.action_sizes()
    assert sizes == {
        S.FOLDED: (4, 3),
        S.EXPANDED: (5, 3),
        S.OPENED: (1, 4),
        S.OBJECT_IN_OPENING: (16, 1),
    }
    p = Perceiver(settings, camera=CAM)
    for build, state, _rule in STATE_SCENES[:4]:
        obs = perceive(build(yaw_rad=0.7), perceiver=p)
        assert obs.state == state
        counts = (len(obs.primary_points), len(obs.complementary_points))
        assert counts == sizes[state]


@pytest.mark.parametrize(
    ("name", "value"),
    [
        ("place_grid_scale", 0.0),
        ("edge_inset_frac", 1.5),
        ("carry_height_m", float("nan")),
        ("opening_margin_px", -1.0),
        ("drag_depth_fracs", ()),
        ("lift_heights_m", (0.1, float("inf"))),
        ("zeta", 0),
        ("depth_window_px", 4),
    ],
)
def test_bad_settings_name_the_value(name, value):
    """Each bad perception setting raises InvalidValueError naming it."""
    with pytest.raises(InvalidValueError) as info:
        PerceptionSettings(**{name: value})
    assert info.value.name == name


def test_table_height_setting():
    """Lift and carry heights are measured from table_z_m."""
    p = Perceiver(PerceptionSettings(table_z_m=0.1), camera=CAM)
    obs = perceive(synthetic.folded_scene(), perceiver=p)
    assert obs.complementary_points[0].position_m[2] == pytest.approx(0.2)


def test_settings_from_toml(tmp_path):
    """[perception] with a nested [perception.segmentation] table loads."""
    path = tmp_path / "p.toml"
    path.write_text(
        "[perception]\nzeta = 5\nopening_method = 'paper'\nlift_heights_m = [0.1, 0.2]\n"
        "[perception.segmentation]\nroi_px = [0, 180, 340, 340]\nopen_kernel_px = 5\n"
    )
    s = PerceptionSettings.from_toml(path)
    assert (s.zeta, s.opening_method, s.lift_heights_m) == (5, "paper", (0.1, 0.2))
    assert s.segmentation.roi_px == (0, 180, 340, 340)
    path.write_text("[perception]\nzeta = 0\n")
    with pytest.raises(ConfigError, match="zeta"):
        PerceptionSettings.from_toml(path)
    path.write_text("[perception]\nzetta = 3\n")
    with pytest.raises(ConfigError, match="unknown"):
        PerceptionSettings.from_toml(path)
    with pytest.raises(InvalidValueError):
        PerceptionSettings(opening_method="hull")


def test_roi_setting_drops_objects_outside():
    """A region of interest around the bag leaves the cube out."""
    roi = PerceptionSettings(
        segmentation=SegmentationSettings(roi_px=(200, 100, 240, 300))
    )
    obs = Perceiver(roi, camera=CAM).perceive(
        render_scene(synthetic.opened_scene(), CAM)
    )
    assert obs.state == S.OPENED and obs.cube_area_px == 0 and obs.object_point is None


@settings(max_examples=15, deadline=None)
@given(
    x=st.floats(0.40, 0.70),
    y=st.floats(-0.25, 0.25),
    yaw=st.floats(-3.1, 3.1),
    state=st.sampled_from([S.FOLDED, S.EXPANDED, S.OPENED, S.OBJECT_IN_OPENING]),
)
def test_any_bag_pose_in_view_keeps_state_and_points_on_the_bag(x, y, yaw, state):
    """Wherever the bag lies in view and however it is turned, the state holds and P points are on it."""
    build = {
        S.FOLDED: synthetic.folded_scene,
        S.EXPANDED: synthetic.expanded_scene,
        S.OPENED: synthetic.opened_scene,
        S.OBJECT_IN_OPENING: synthetic.object_in_opening_scene,
    }[state]
    kw = (
        {}
        if state == S.OBJECT_IN_OPENING
        else {"cube_center_m": (x, y + 0.3 if y < 0 else y - 0.3)}
    )
    scene = build(yaw_rad=yaw, center=(x, y), **kw)
    obs = perceive(scene)
    assert obs.state == state, obs.reason
    # Learners fix a state's table size on first sight: every frame must match it.
    assert ActionSpace.for_observation(obs) == ActionSpace.default(state)
    if state != S.OPENED:
        assert all(_on_bag(scene, p.position_m) for p in obs.primary_points)


@pytest.mark.parametrize(
    ("heights", "expected"),
    [
        ((), "a non-empty list of finite numbers"),
        ((0.1, float("nan")), "a non-empty list of finite numbers"),
        ((0.1, 0.0), "heights > 0 m"),
    ],
)
def test_bad_lift_heights_say_what_is_expected(heights, expected):
    """An empty list, a NaN or a height <= 0 each name lift_heights_m and what it needs."""
    with pytest.raises(InvalidValueError, match="lift_heights_m") as err:
        PerceptionSettings(lift_heights_m=heights)
    assert expected in str(err.value)
