"""The Camera protocol every source implements."""

from __future__ import annotations

from typing import Protocol, runtime_checkable

from perception.frames import RGBDFrame


@runtime_checkable
class Camera(Protocol):
    """A source of RGB-D frames.

    ``start`` acquires the device (or opens the files), ``read`` returns the
    next frame, ``stop`` releases everything; a stopped camera may be started
    again. Sources raise :class:`~perception.errors.CameraError` on failure.
    """

    name: str

    def start(self) -> None:
        """Open the source."""
        ...

    def read(self) -> RGBDFrame:
        """The next frame (colour, aligned depth in metres, intrinsics)."""
        ...

    def stop(self) -> None:
        """Release the source."""
        ...
