"""The ``realsense`` camera source: Intel RealSense colour + depth via ``pyrealsense2``.

Depth is aligned to the colour image with the library's own ``rs.align(
rs.stream.color)``, scaled to metres with the depth sensor's depth scale, and
returned with the colour stream's intrinsics. The frame-reading half
(:class:`RealSenseFrameReader`) only needs a ``wait_for_frames`` callable, so
the same code runs on a live ``rs.pipeline`` and on an ``rs.software_device``
feeding an ``rs.syncer`` (how the tests exercise it without a camera).
``pyrealsense2`` is imported only when a RealSense source is used.
"""

from __future__ import annotations

import logging
import time
from collections.abc import Callable
from typing import Any

import numpy as np

from perception.errors import CameraError
from perception.frames import RGBDFrame
from perception.intrinsics import CameraIntrinsics

log = logging.getLogger(__name__)

NAME = "realsense"


def import_pyrealsense2() -> Any:
    """Import ``pyrealsense2`` or raise CameraError saying how to install it."""
    try:
        import pyrealsense2 as rs
    except ImportError as exc:  # the wheel needs libusb at import time
        raise CameraError(
            NAME,
            f"pyrealsense2 is not importable ({exc}); install the 'realsense' extra "
            "(pip install 'bagbot[realsense]') and libusb",
        ) from exc
    return rs


def intrinsics_from_rs(rs_intrinsics: Any) -> CameraIntrinsics:
    """Convert ``rs.intrinsics`` to :class:`CameraIntrinsics`."""
    return CameraIntrinsics(
        width=int(rs_intrinsics.width),
        height=int(rs_intrinsics.height),
        fx=float(rs_intrinsics.fx),
        fy=float(rs_intrinsics.fy),
        ppx=float(rs_intrinsics.ppx),
        ppy=float(rs_intrinsics.ppy),
        coeffs=tuple(float(c) for c in rs_intrinsics.coeffs),
    )


def depth_scale_of(device: Any) -> float:
    """Metres per depth unit of the first depth sensor of ``device``."""
    rs = import_pyrealsense2()
    for sensor in device.query_sensors():
        if sensor.is_depth_sensor():
            return float(sensor.as_depth_sensor().get_depth_scale())
    # A software device's depth sensor may only carry the depth_units option.
    for sensor in device.query_sensors():
        if sensor.supports(rs.option.depth_units):
            return float(sensor.get_option(rs.option.depth_units))
    raise CameraError(NAME, "the device has no depth sensor")


class RealSenseFrameReader:
    """Turn RealSense framesets into aligned :class:`RGBDFrame` s.

    Args:
        wait_for_frames: ``pipeline.wait_for_frames`` or ``syncer.wait_for_frames``
            (called with a timeout in milliseconds).
        depth_scale_m: Metres per depth unit (the depth sensor's depth scale).
        timeout_ms: How long one read may wait for a colour + depth pair.
    """

    def __init__(
        self,
        wait_for_frames: Callable[[int], Any],
        depth_scale_m: float,
        timeout_ms: int = 5000,
    ) -> None:
        rs = import_pyrealsense2()
        if not depth_scale_m > 0:
            raise CameraError(NAME, f"depth scale {depth_scale_m!r} m/unit is not > 0")
        self._rs = rs
        self._wait = wait_for_frames
        self.depth_scale_m = float(depth_scale_m)
        self.timeout_ms = int(timeout_ms)
        self._align = rs.align(rs.stream.color)

    def read(self) -> RGBDFrame:
        """Wait for a frameset holding both streams, align depth to colour, convert."""
        rs = self._rs
        deadline = time.monotonic() + self.timeout_ms / 1000.0
        while True:
            remaining_ms = max(1, int((deadline - time.monotonic()) * 1000))
            try:
                frames = self._wait(remaining_ms)
            except RuntimeError as exc:  # rs.error derives from RuntimeError
                raise CameraError(
                    NAME, f"no frames within {self.timeout_ms} ms ({exc})"
                ) from exc
            # A syncer may deliver a lone stream first; wait for a full pair.
            if frames.get_color_frame() and frames.get_depth_frame():
                break
            if time.monotonic() >= deadline:
                raise CameraError(
                    NAME, f"no colour + depth pair within {self.timeout_ms} ms"
                )
        aligned = self._align.process(frames)
        color = aligned.get_color_frame()
        depth = aligned.get_depth_frame()
        if not color or not depth:
            raise CameraError(NAME, "alignment returned no colour or no depth frame")
        fmt = color.profile.format()
        color_px = np.asanyarray(color.get_data())
        if fmt == rs.format.rgb8:
            color_bgr = np.ascontiguousarray(color_px[..., ::-1])
        elif fmt == rs.format.bgr8:
            color_bgr = np.array(color_px, copy=True)
        else:
            raise CameraError(
                NAME, f"colour format {fmt} unsupported (need bgr8 or rgb8)"
            )
        depth_units = np.asanyarray(depth.get_data())
        depth_m = depth_units.astype(np.float32) * np.float32(self.depth_scale_m)
        k = intrinsics_from_rs(color.profile.as_video_stream_profile().get_intrinsics())
        return RGBDFrame(color_bgr, depth_m, k, color.get_timestamp() / 1000.0)


class RealSenseCamera:
    """A RealSense camera: a live ``rs.pipeline`` or any frameset source.

    Args:
        width, height, fps: Colour and depth stream settings (640x480 @ 30 as
            in the paper's cell).
        serial: Pick one device by serial number (None: the first).
        timeout_ms: How long a read waits for a frame pair.
    """

    name = NAME

    def __init__(
        self,
        width: int = 640,
        height: int = 480,
        fps: int = 30,
        serial: str | None = None,
        timeout_ms: int = 5000,
    ) -> None:
        self.width = width
        self.height = height
        self.fps = fps
        self.serial = serial
        self.timeout_ms = timeout_ms
        self._pipeline: Any = None
        self._reader: RealSenseFrameReader | None = None
        self._source: (
            tuple[Callable[[int], Any], float, Callable[[], None] | None] | None
        ) = None

    @classmethod
    def from_source(
        cls,
        wait_for_frames: Callable[[int], Any],
        depth_scale_m: float,
        stop: Callable[[], None] | None = None,
        timeout_ms: int = 5000,
    ) -> RealSenseCamera:
        """A camera over an existing frameset source (a syncer fed by a software device)."""
        camera = cls(timeout_ms=timeout_ms)
        camera._source = (wait_for_frames, depth_scale_m, stop)
        return camera

    @classmethod
    def from_software_device(
        cls, device: Any, syncer: Any, timeout_ms: int = 5000
    ) -> RealSenseCamera:
        """A camera over an ``rs.software_device`` whose sensors feed ``syncer``."""
        return cls.from_source(
            syncer.wait_for_frames, depth_scale_of(device), None, timeout_ms
        )

    def start(self) -> None:
        """Start the pipeline (or attach to the given source)."""
        if self._source is not None:
            wait, scale, _ = self._source
            self._reader = RealSenseFrameReader(wait, scale, self.timeout_ms)
            return
        rs = import_pyrealsense2()
        pipeline = rs.pipeline()
        config = rs.config()
        if self.serial:
            config.enable_device(self.serial)
        config.enable_stream(
            rs.stream.depth, self.width, self.height, rs.format.z16, self.fps
        )
        config.enable_stream(
            rs.stream.color, self.width, self.height, rs.format.bgr8, self.fps
        )
        try:
            profile = pipeline.start(config)
        except RuntimeError as exc:
            raise CameraError(NAME, f"cannot start the pipeline ({exc})") from exc
        try:
            scale = float(profile.get_device().first_depth_sensor().get_depth_scale())
        except RuntimeError as exc:
            pipeline.stop()
            raise CameraError(NAME, f"no depth sensor ({exc})") from exc
        self._pipeline = pipeline
        self._reader = RealSenseFrameReader(
            pipeline.wait_for_frames, scale, self.timeout_ms
        )
        log.info(
            "realsense started: %dx%d @ %d, depth scale %g m",
            self.width,
            self.height,
            self.fps,
            scale,
        )

    def read(self) -> RGBDFrame:
        """One aligned RGB-D frame."""
        if self._reader is None:
            raise CameraError(NAME, "read() before start()")
        return self._reader.read()

    def stop(self) -> None:
        """Stop the pipeline (or the given source's ``stop``)."""
        if self._pipeline is not None:
            try:
                self._pipeline.stop()
            finally:
                self._pipeline = None
        if self._source is not None and self._source[2] is not None:
            self._source[2]()
        self._reader = None
