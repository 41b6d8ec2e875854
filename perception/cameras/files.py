"""The ``files`` camera source: colour PNG/JPG, depth 16-bit PNG (mm) or .npy (m).

Also the loaders the CLI uses (:func:`load_color`, :func:`load_depth`,
:func:`load_frame`) and :func:`save_frame`, which writes a frame in the same
formats (colour PNG, depth PNG in millimetres, intrinsics JSON).
"""

from __future__ import annotations

import glob
import logging
from collections.abc import Sequence
from pathlib import Path

import cv2
import numpy as np

from perception.errors import (
    CameraError,
    FrameDtypeError,
    FrameShapeError,
    ImageReadError,
    ImageWriteError,
)
from perception.frames import RGBDFrame
from perception.intrinsics import CameraIntrinsics

log = logging.getLogger(__name__)

#: Millimetres to metres: the unit of 16-bit depth PNGs (RealSense z16 default).
DEPTH_PNG_SCALE_M = 0.001
#: Farthest depth a .npy may hold, metres (a z16 PNG tops out at 65.535 m).
MAX_DEPTH_M = 100.0


def _check_file(path: Path) -> None:
    if not path.exists():
        raise ImageReadError(str(path), "file not found")
    if not path.is_file():
        raise ImageReadError(str(path), "not a regular file")
    if path.stat().st_size == 0:
        raise ImageReadError(str(path), "the file is empty (0 bytes)")


def load_color(path: str | Path) -> np.ndarray:
    """Read a colour image as (H, W, 3) uint8 BGR (grey images become 3 channels)."""
    path = Path(path)
    _check_file(path)
    raw = cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
    if raw is None:
        raise ImageReadError(str(path), "not a readable image (PNG or JPG expected)")
    if raw.size == 0:
        raise ImageReadError(str(path), "the image has no pixels")
    channels = 1 if raw.ndim == 2 else raw.shape[2]
    if raw.dtype != np.uint8 and channels == 1:  # a depth PNG: not a grey frame
        raise ImageReadError(
            str(path),
            f"a {8 * raw.dtype.itemsize}-bit image of one channel (a depth PNG?), "
            "expected a colour image",
        )
    image = cv2.imread(str(path), cv2.IMREAD_COLOR)
    assert image is not None  # read above
    return image


def load_depth(path: str | Path, png_scale_m: float = DEPTH_PNG_SCALE_M) -> np.ndarray:
    """Read depth as (H, W) float32 metres: 16-bit PNG times ``png_scale_m``, or .npy (m)."""
    path = Path(path)
    _check_file(path)
    if path.suffix.lower() == ".npy":
        try:
            depth = np.load(path, allow_pickle=False)
        except (ValueError, OSError) as exc:
            raise ImageReadError(
                str(path), f"not a readable .npy array ({exc})"
            ) from None
        if not np.issubdtype(depth.dtype, np.floating):
            raise FrameDtypeError(
                "depth_m", f"dtype {depth.dtype} in {path}", "a float .npy in metres"
            )
        if depth.ndim != 2 or depth.size == 0:
            raise FrameShapeError("depth_m", f"shape {depth.shape} in {path}", "(H, W)")
        finite = depth[np.isfinite(depth)]
        if finite.size and not 0.0 <= finite.min() <= finite.max() <= MAX_DEPTH_M:
            raise ImageReadError(
                str(path),
                f"depth from {finite.min():g} to {finite.max():g} m: expected "
                f"0 .. {MAX_DEPTH_M:g} m (0 or NaN for holes)",
            )
        return depth.astype(np.float32, copy=False)
    depth = cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
    if depth is None:
        raise ImageReadError(
            str(path), "not a readable image (16-bit PNG or .npy expected)"
        )
    if depth.dtype != np.uint16:
        raise FrameDtypeError(
            "depth_m", f"dtype {depth.dtype} in {path}", "a 16-bit PNG in millimetres"
        )
    if depth.ndim != 2:
        raise FrameShapeError(
            "depth_m", f"shape {depth.shape} in {path}", "a single-channel depth PNG"
        )
    return depth.astype(np.float32) * np.float32(png_scale_m)


def load_frame(
    color: str | Path,
    depth: str | Path | None = None,
    intrinsics: str | Path | CameraIntrinsics | None = None,
    timestamp_s: float = 0.0,
) -> RGBDFrame:
    """Read one frame from files (validated as an :class:`RGBDFrame`)."""
    color_bgr = load_color(color)
    depth_m = load_depth(depth) if depth is not None else None
    k = intrinsics
    if k is not None and not isinstance(k, CameraIntrinsics):
        k = CameraIntrinsics.from_json(k)
    return RGBDFrame(color_bgr, depth_m, k, timestamp_s)


def save_frame(
    frame: RGBDFrame, directory: str | Path, stem: str = "frame"
) -> dict[str, Path]:
    """Write ``<stem>_color.png``, ``<stem>_depth.png`` (uint16 mm) and ``<stem>_intrinsics.json``.

    Returns the paths written, keyed "color", "depth", "intrinsics".
    """
    directory = Path(directory)
    try:
        directory.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise ImageWriteError(
            str(directory), f"cannot create the folder ({exc})"
        ) from exc
    out: dict[str, Path] = {"color": directory / f"{stem}_color.png"}
    if not cv2.imwrite(str(out["color"]), frame.color_bgr):
        raise ImageWriteError(str(out["color"]), "cv2.imwrite failed")
    if frame.depth_m is not None:
        out["depth"] = directory / f"{stem}_depth.png"
        mm = np.nan_to_num(frame.depth_m, nan=0.0, posinf=0.0, neginf=0.0)
        mm = np.clip(np.rint(mm / DEPTH_PNG_SCALE_M), 0, 65535).astype(np.uint16)
        if not cv2.imwrite(str(out["depth"]), mm):
            raise ImageWriteError(str(out["depth"]), "cv2.imwrite failed")
    if frame.intrinsics is not None:
        out["intrinsics"] = directory / f"{stem}_intrinsics.json"
        frame.intrinsics.to_json(out["intrinsics"])
    return out


def _expand(spec: str | Path | Sequence[str | Path] | None) -> list[Path]:
    if spec is None:
        return []
    if isinstance(spec, (str, Path)):
        text = str(spec)
        if any(ch in text for ch in "*?["):
            return [Path(p) for p in sorted(glob.glob(text))]
        return [Path(text)]
    return [Path(p) for p in spec]


class FileCamera:
    """Frames from image files, in order; a single image repeats forever.

    Args:
        color: A colour image path, a glob pattern, or a list of paths.
        depth: Matching depth files (same count), or None.
        intrinsics: An intrinsics JSON path or a CameraIntrinsics, or None.
        loop: Start over after the last frame (else read() raises CameraError).
        period_s: Timestamp step between frames, seconds.
    """

    name = "files"

    def __init__(
        self,
        color: str | Path | Sequence[str | Path],
        depth: str | Path | Sequence[str | Path] | None = None,
        intrinsics: str | Path | CameraIntrinsics | None = None,
        loop: bool = True,
        period_s: float = 1.0 / 30.0,
    ) -> None:
        self.color_paths = _expand(color)
        self.depth_paths = _expand(depth)
        self.intrinsics_spec = intrinsics
        self.loop = loop
        self.period_s = period_s
        self._index = 0
        self._intrinsics: CameraIntrinsics | None = None
        self._started = False

    def start(self) -> None:
        """Check the files exist, the first frame decodes, and read the intrinsics."""
        if not self.color_paths:
            raise CameraError(self.name, "no colour image matched")
        if self.depth_paths and len(self.depth_paths) != len(self.color_paths):
            raise CameraError(
                self.name,
                f"{len(self.color_paths)} colour but {len(self.depth_paths)} depth files",
            )
        for path in [*self.color_paths, *self.depth_paths]:
            _check_file(path)
        # A file that is no image is refused here, before the arm is connected.
        load_color(self.color_paths[0])
        if self.depth_paths:
            load_depth(self.depth_paths[0])
        spec = self.intrinsics_spec
        if spec is None or isinstance(spec, CameraIntrinsics):
            self._intrinsics = spec
        else:
            self._intrinsics = CameraIntrinsics.from_json(spec)
        self._index = 0
        self._started = True

    def read(self) -> RGBDFrame:
        """The next frame."""
        if not self._started:
            raise CameraError(self.name, "read() before start()")
        if self._index >= len(self.color_paths):
            if not self.loop:
                raise CameraError(self.name, "no more frames")
            self._index = 0
        i = self._index
        self._index += 1
        depth = self.depth_paths[i] if self.depth_paths else None
        log.debug("files camera: frame %d from %s", i, self.color_paths[i])
        return load_frame(
            self.color_paths[i], depth, self._intrinsics, i * self.period_s
        )

    def stop(self) -> None:
        """Nothing to release; marks the source stopped."""
        self._started = False
