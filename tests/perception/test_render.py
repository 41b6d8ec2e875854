"""The synthetic renderer: colours inside the thresholds, exact depth, ground truth."""

import cv2
import numpy as np
import pytest

from perception import synthetic
from perception.geometry import default_camera, deproject_pixels
from perception.render import (
    BAG_BGR,
    CUBE_BGR,
    LABEL_BGR,
    OPENING_BGR,
    Scene,
    draw_pixel_scene,
    project_xy,
    render_scene,
    scene_areas_px,
)
from perception.segmentation import SegmentationSettings
from plugins.errors import InvalidValueError

CAM = default_camera()


def _in(colour, lower, upper):
    hsv = cv2.cvtColor(np.uint8([[colour]]), cv2.COLOR_BGR2HSV)[0, 0]
    return all(lo <= v <= hi for v, lo, hi in zip(hsv, lower, upper, strict=True))


def test_colours_fall_in_the_default_thresholds():
    """Bag (and opening), label and cube colours are inside their HSV ranges only."""
    s = SegmentationSettings()
    bag = (s.bag_hsv_lower, s.bag_hsv_upper)
    label = (s.label_hsv_lower, s.label_hsv_upper)
    cube = (s.cube_hsv_lower, s.cube_hsv_upper)
    assert _in(BAG_BGR, *bag) and _in(OPENING_BGR, *bag)
    assert (
        _in(LABEL_BGR, *label)
        and not _in(LABEL_BGR, *bag)
        and not _in(LABEL_BGR, *cube)
    )
    assert (
        _in(CUBE_BGR, *cube) and not _in(CUBE_BGR, *bag) and not _in(CUBE_BGR, *label)
    )
    assert not any(_in((0, 0, 0), *r) for r in (bag, label, cube))


def test_depth_is_exact_on_each_surface():
    """Deprojecting the rendered depth gives the table, bag top and cube top heights."""
    scene = synthetic.object_in_opening_scene()
    frame = render_scene(scene, CAM)
    cube_px = project_xy(
        np.array([scene.cube_center_m]), scene.bag_top_z_m + scene.cube_size_m, CAM
    )
    table_px = np.array([[20.0, 20.0]])
    bag_px = project_xy(np.array([[0.45, 0.0]]), scene.bag_top_z_m, CAM)
    pts = deproject_pixels(
        np.vstack([table_px, bag_px, cube_px]), frame.depth_m, CAM, window=1
    )
    assert pts[0, 2] == pytest.approx(0.0, abs=1e-5)
    assert pts[1, 2] == pytest.approx(scene.bag_top_z_m, abs=1e-5)
    assert pts[2, 2] == pytest.approx(scene.bag_top_z_m + scene.cube_size_m, abs=1e-5)
    assert np.allclose(pts[2, :2], scene.cube_center_m, atol=2e-3)


def test_noise_is_seeded():
    """Depth noise has the asked spread and repeats with the same seed."""
    scene = synthetic.opened_scene()
    a = render_scene(scene, CAM, 0.003, np.random.default_rng(1))
    b = render_scene(scene, CAM, 0.003, np.random.default_rng(1))
    exact = render_scene(scene, CAM)
    assert np.array_equal(a.depth_m, b.depth_m)
    assert np.std(a.depth_m - exact.depth_m) == pytest.approx(0.003, rel=0.05)


def test_ground_truth_areas_match_the_synthetic_design():
    """Synthetic scenes land on the intended side of Bag 1's thresholds."""
    folded = scene_areas_px(synthetic.folded_scene(), CAM)
    expanded = scene_areas_px(synthetic.expanded_scene(), CAM)
    opened = scene_areas_px(synthetic.opened_scene(), CAM)
    assert folded["bag_area"] < 25000 < expanded["bag_area"]
    assert 0 < expanded["opening_area"] < 150 < opened["opening_area"] < 3900


def test_cube_rests_on_the_bag_inside_the_outline():
    """The cube's bottom is on the bag top when its centre is on the bag."""
    s3 = synthetic.object_in_opening_scene()
    s2 = synthetic.opened_scene()
    assert s3.cube_on_bag() and s3.cube_bottom_z_m() == pytest.approx(s3.bag_top_z_m)
    assert not s2.cube_on_bag() and s2.cube_bottom_z_m() == 0.0


def test_scene_validation():
    """Malformed scenes raise InvalidValueError."""
    with pytest.raises(InvalidValueError):
        Scene(bag_polygon_m=np.zeros((2, 2)))
    with pytest.raises(InvalidValueError):
        Scene(label_points_m=np.zeros((3, 3)))
    with pytest.raises(InvalidValueError):
        Scene(cube_size_m=-1)


def test_pixel_scene_helper_draws_in_pixels():
    """draw_pixel_scene puts each colour where it is asked to."""
    img = draw_pixel_scene(
        100,
        80,
        [(10, 10), (60, 10), (60, 60), (10, 60)],
        [(30, 30)],
        4,
        [(70, 20), (80, 20), (80, 30), (70, 30)],
    )
    assert tuple(img[50, 50]) == BAG_BGR
    assert tuple(img[30, 30]) == LABEL_BGR
    assert tuple(img[25, 75]) == CUBE_BGR
    assert tuple(img[75, 5]) == (0, 0, 0)
