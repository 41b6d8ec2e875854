"""A RealSense stand-in: ``rs.software_device`` with a depth and a colour sensor feeding a syncer.

The library's own syncer and alignment run on frames pushed from numpy, so the
real ``RealSenseCamera`` code path is exercised without a camera.
"""

from __future__ import annotations

import numpy as np
import pyrealsense2 as rs

W, H, F = 64, 48, 60.0


def _intrinsics() -> rs.intrinsics:
    k = rs.intrinsics()
    k.width, k.height, k.fx, k.fy, k.ppx, k.ppy = W, H, F, F, W / 2, H / 2
    k.model, k.coeffs = rs.distortion.none, [0.0] * 5
    return k


def _video_stream(
    kind: rs.stream, uid: int, bpp: int, fmt: rs.format
) -> rs.video_stream:
    vs = rs.video_stream()
    vs.type, vs.index, vs.uid = kind, 0, uid
    vs.width, vs.height, vs.fps, vs.bpp, vs.fmt, vs.intrinsics = (
        W,
        H,
        30,
        bpp,
        fmt,
        _intrinsics(),
    )
    return vs


class SoftwareCameraRig:
    """Depth (z16, mm) and colour (bgr8) of the same size and pose, pushed on demand."""

    def __init__(self) -> None:
        self.device = rs.software_device()
        self.depth = self.device.add_sensor("Depth")
        self.color = self.device.add_sensor("Color")
        self.depth_profile = self.depth.add_video_stream(
            _video_stream(rs.stream.depth, 0, 2, rs.format.z16)
        )
        self.depth.add_read_only_option(rs.option.depth_units, 0.001)
        self.color_profile = self.color.add_video_stream(
            _video_stream(rs.stream.color, 1, 3, rs.format.bgr8)
        )
        same = rs.extrinsics()
        same.rotation, same.translation = [1, 0, 0, 0, 1, 0, 0, 0, 1], [0.0, 0.0, 0.0]
        self.depth_profile.register_extrinsics_to(self.color_profile, same)
        self.device.create_matcher(rs.matchers.default)
        self.syncer = rs.syncer()
        self.depth.open(self.depth_profile)
        self.color.open(self.color_profile)
        self.depth.start(self.syncer)
        self.color.start(self.syncer)
        self._keep: list[np.ndarray] = []
        self.n = 0

    def push(self, depth_mm: np.ndarray, color_bgr: np.ndarray) -> None:
        """Push one depth + colour pair."""
        self.n += 1
        for sensor, profile, pixels, bpp in (
            (self.depth, self.depth_profile, depth_mm.astype(np.uint16), 2),
            (self.color, self.color_profile, color_bgr.astype(np.uint8), 3),
        ):
            frame = rs.software_video_frame()
            frame.pixels, frame.stride, frame.bpp = pixels, pixels.shape[1] * bpp, bpp
            frame.timestamp, frame.frame_number = self.n * 33.3, self.n
            frame.domain = rs.timestamp_domain.hardware_clock
            frame.profile = profile.as_video_stream_profile()
            self._keep.append(pixels)  # the library reads the buffer after the call
            sensor.on_video_frame(frame)

    def close(self) -> None:
        """Stop and close both sensors."""
        for sensor in (self.depth, self.color):
            sensor.stop()
            sensor.close()
