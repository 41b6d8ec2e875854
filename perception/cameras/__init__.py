"""Camera sources behind one interface: ``start()``, ``read() -> RGBDFrame``, ``stop()``.

``files`` reads colour/depth images from disk; ``realsense`` reads an Intel
RealSense through ``pyrealsense2`` (the optional ``realsense`` extra).
"""

from perception.cameras.base import Camera

__all__ = ["Camera"]
