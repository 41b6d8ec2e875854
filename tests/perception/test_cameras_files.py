"""The files camera source and the frame loaders: formats and bad input."""

import cv2
import numpy as np
import pytest

from bagbot import registry
from perception import synthetic
from perception.cameras import Camera
from perception.cameras.files import FileCamera, load_depth, load_frame, save_frame
from perception.errors import (
    CameraError,
    FrameDtypeError,
    FrameSizeMismatchError,
    ImageReadError,
)
from perception.geometry import default_camera
from perception.render import render_scene


@pytest.fixture
def saved(tmp_path):
    frame = render_scene(synthetic.opened_scene(), default_camera())
    return frame, save_frame(frame, tmp_path, "f")


def test_save_and_load_round_trip(saved):
    """Colour is exact; depth survives the mm PNG within 0.5 mm; intrinsics equal."""
    frame, paths = saved
    back = load_frame(paths["color"], paths["depth"], paths["intrinsics"])
    assert np.array_equal(back.color_bgr, frame.color_bgr)
    assert np.max(np.abs(back.depth_m - frame.depth_m)) <= 0.0005 + 1e-6
    assert back.intrinsics == frame.intrinsics


def test_npy_depth_in_metres(tmp_path):
    """A float .npy is metres; an integer one is refused."""
    np.save(tmp_path / "d.npy", np.full((4, 5), 1.25))
    assert load_depth(tmp_path / "d.npy").dtype == np.float32
    np.save(tmp_path / "i.npy", np.ones((4, 5), np.uint16))
    with pytest.raises(FrameDtypeError, match="float"):
        load_depth(tmp_path / "i.npy")


def test_bad_image_files(tmp_path, saved):
    """Missing, empty, unreadable images and 8-bit depth raise specific errors."""
    with pytest.raises(ImageReadError, match="not found"):
        load_frame(tmp_path / "nope.png")
    (tmp_path / "empty.png").write_bytes(b"")
    with pytest.raises(ImageReadError, match="empty"):
        load_frame(tmp_path / "empty.png")
    (tmp_path / "junk.png").write_bytes(b"not a png at all")
    with pytest.raises(ImageReadError, match="readable"):
        load_frame(tmp_path / "junk.png")
    cv2.imwrite(str(tmp_path / "d8.png"), np.ones((480, 640), np.uint8))
    with pytest.raises(FrameDtypeError, match="16-bit"):
        load_depth(tmp_path / "d8.png")
    cv2.imwrite(str(tmp_path / "small.png"), np.ones((240, 320), np.uint16))
    with pytest.raises(FrameSizeMismatchError):
        load_frame(saved[1]["color"], tmp_path / "small.png")


def test_file_camera_sequence_and_loop(tmp_path):
    """A glob of frames plays in order, loops, or ends with CameraError."""
    cam_model = default_camera()
    for i, build in enumerate((synthetic.folded_scene, synthetic.opened_scene)):
        save_frame(render_scene(build(), cam_model), tmp_path, f"{i:02d}")
    cam = FileCamera(
        str(tmp_path / "*_color.png"),
        str(tmp_path / "*_depth.png"),
        tmp_path / "00_intrinsics.json",
        loop=False,
    )
    assert isinstance(cam, Camera)
    cam.start()
    a, b = cam.read(), cam.read()
    assert a.timestamp_s < b.timestamp_s and a.intrinsics is not None
    with pytest.raises(CameraError, match="no more frames"):
        cam.read()
    cam.stop()
    with pytest.raises(CameraError, match="before start"):
        cam.read()
    looping = FileCamera(tmp_path / "00_color.png")
    looping.start()
    assert looping.read().depth_m is None and looping.read() is not None


def test_file_camera_errors(tmp_path):
    """No match and mismatched counts are CameraErrors at start()."""
    with pytest.raises(CameraError, match="no colour"):
        FileCamera(str(tmp_path / "*.png")).start()
    save_frame(render_scene(synthetic.folded_scene(), default_camera()), tmp_path, "a")
    with pytest.raises(CameraError, match="1 colour but 2 depth"):
        FileCamera(tmp_path / "a_color.png", [tmp_path / "a_depth.png"] * 2).start()


def test_registered_camera_factory(tmp_path):
    """The registry's "files" factory builds a working source."""
    save_frame(render_scene(synthetic.folded_scene(), default_camera()), tmp_path, "a")
    cam = registry.load(autoload=False).cameras.create(
        "files", color=str(tmp_path / "a_color.png")
    )
    cam.start()
    assert cam.read().width == 640


def test_a_depth_png_given_as_the_colour_image_is_refused(saved, tmp_path):
    """The 16-bit depth PNG as the colour file: ImageReadError naming its depth, not a black frame."""
    from perception.cameras.files import load_color

    _, paths = saved
    with pytest.raises(ImageReadError, match="16-bit image of one channel") as err:
        load_color(paths["depth"])
    assert str(paths["depth"]) in str(err.value)
    grey = tmp_path / "grey.png"
    cv2.imwrite(str(grey), np.full((6, 8), 128, np.uint8))
    assert load_color(grey).shape == (6, 8, 3)  # 8-bit grey is still taken
    colour16 = tmp_path / "c16.png"
    cv2.imwrite(str(colour16), np.full((6, 8, 3), 40000, np.uint16))
    assert load_color(colour16).dtype == np.uint8  # so is a 16-bit colour PNG
