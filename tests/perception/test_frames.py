"""RGBDFrame validation: dtype, shape, size agreement, empty depth."""

import numpy as np
import pytest

from perception.errors import (
    EmptyDepthError,
    FrameDtypeError,
    FrameShapeError,
    FrameSizeMismatchError,
)
from perception.frames import RGBDFrame
from perception.geometry import CameraIntrinsics

COLOR = np.zeros((48, 64, 3), np.uint8)
K = CameraIntrinsics(64, 48, 60.0, 60.0, 32.0, 24.0)


def test_valid_frames():
    """Colour-only and RGB-D frames with matching intrinsics are accepted."""
    f = RGBDFrame(COLOR, np.ones((48, 64), np.float32), K, 1.5)
    assert (f.width, f.height, f.has_depth) == (64, 48, True)
    assert not RGBDFrame(COLOR).has_depth


@pytest.mark.parametrize(
    ("kwargs", "error", "match"),
    [
        ({"color_bgr": COLOR.astype(np.float32)}, FrameDtypeError, "uint8"),
        ({"color_bgr": np.zeros((48, 64), np.uint8)}, FrameShapeError, "3 BGR"),
        ({"color_bgr": np.zeros((0, 64, 3), np.uint8)}, FrameShapeError, "non-empty"),
        ({"color_bgr": [[1, 2, 3]]}, FrameDtypeError, "numpy"),
        ({"depth_m": np.ones((48, 64), np.uint16)}, FrameDtypeError, "float32"),
        ({"depth_m": np.ones((48, 64, 1), np.float32)}, FrameShapeError, "depth_m"),
        ({"depth_m": np.ones((24, 32), np.float32)}, FrameSizeMismatchError, "32x24"),
        ({"depth_m": np.zeros((48, 64), np.float32)}, EmptyDepthError, "all zero"),
        ({"depth_m": np.full((48, 64), np.nan, np.float32)}, EmptyDepthError, "depth"),
        (
            {"intrinsics": CameraIntrinsics(640, 480, 1, 1, 0, 0)},
            FrameSizeMismatchError,
            "640x480",
        ),
    ],
)
def test_bad_frames(kwargs, error, match):
    """Each malformed frame raises its specific error naming the field."""
    args = {"color_bgr": COLOR, **kwargs}
    with pytest.raises(error, match=match):
        RGBDFrame(**args)
