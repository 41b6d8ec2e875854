"""The overhead RGB-D camera of the physics world: MuJoCo's offscreen colour and depth.

Frames are rendered at the cell camera's resolution and field of view from its
pose (:func:`bagbot.physics.scene.camera_xml`), the arm's geom group hidden,
and returned as :class:`perception.frames.RGBDFrame` (BGR colour, depth in
metres along the optical axis, as a RealSense aligns it).
"""

from __future__ import annotations

import os

import numpy as np

from bagbot.physics.bag import face_normals_z
from bagbot.physics.errors import RenderUnavailableError
from bagbot.physics.sim import ARM_GROUP, CellSim
from perception.frames import RGBDFrame
from perception.geometry import CameraModel


class PhysicsCamera:
    """Renders RGB-D frames of a :class:`CellSim` (the GL context made by :meth:`check` or the first frame)."""

    def __init__(self, sim: CellSim, camera: CameraModel) -> None:
        self.sim = sim
        self.camera = camera
        self._renderer = None
        self._option = None

    def check(self) -> None:
        """Create the GL context now: RenderUnavailableError before a run starts, not at its first frame."""
        self._ready()

    def _ready(self) -> None:
        if self._renderer is not None:
            return
        mujoco = self.sim.mujoco
        intr = self.camera.intrinsics
        model = self.sim.model
        model.vis.global_.offwidth = max(model.vis.global_.offwidth, intr.width)
        model.vis.global_.offheight = max(model.vis.global_.offheight, intr.height)
        try:
            self._renderer = mujoco.Renderer(model, intr.height, intr.width)
        except Exception as exc:  # mujoco.FatalError, PyOpenGL's errors, ...
            first = str(exc).strip().splitlines()[0] if str(exc).strip() else ""
            raise RenderUnavailableError(
                os.environ.get("MUJOCO_GL", ""), f"{type(exc).__name__}: {first}"
            ) from exc
        option = mujoco.MjvOption()
        option.geomgroup[ARM_GROUP] = 0
        self._option = option

    def _label_sides(self) -> None:
        """Show a label only when its side of the cloth faces the camera (up)."""
        mesh = self.sim.bag
        if mesh is None:
            return
        up = face_normals_z(self.sim.bag_positions(), mesh.label_faces) > 0.0
        self.sim.model.geom_rgba[self.sim.label_geoms, 3] = up.astype(float)

    def frame(self, timestamp_s: float = 0.0) -> RGBDFrame:
        """One colour + depth frame of the current simulation state."""
        self._ready()
        self.sim.forward()  # sleeping bodies' geoms where their bodies are
        self._label_sides()
        r = self._renderer
        assert r is not None
        r.disable_depth_rendering()
        r.update_scene(self.sim.data, camera="overhead", scene_option=self._option)
        rgb = r.render()
        r.enable_depth_rendering()
        r.update_scene(self.sim.data, camera="overhead", scene_option=self._option)
        depth = r.render().astype(np.float32)
        r.disable_depth_rendering()
        bgr = np.ascontiguousarray(rgb[:, :, ::-1])
        return RGBDFrame(
            color_bgr=bgr,
            depth_m=depth,
            intrinsics=self.camera.intrinsics,
            timestamp_s=float(timestamp_s),
        )

    def close(self) -> None:
        """Free the GL context."""
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None
