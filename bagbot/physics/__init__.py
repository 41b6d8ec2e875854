"""The physics world (``--world mujoco``): the cell, the cube and a cloth bag in MuJoCo.

Needs the ``[physics]`` extra (the ``mujoco`` wheel) and, for the camera, an
offscreen GL backend (EGL or OSMesa); :func:`ensure_gl_backend` picks one when
``MUJOCO_GL`` is unset. See docs/physics-world.md.
"""

from __future__ import annotations

import os

#: The values mujoco takes for ``MUJOCO_GL`` (it raises at import on any other).
GL_BACKENDS = ("egl", "osmesa", "glfw", "glx", "cgl", "wgl", "disable", "disabled")


def ensure_gl_backend() -> str:
    """Set ``MUJOCO_GL`` to ``egl`` when unset (headless rendering); return it.

    Must run before ``mujoco`` is first imported: the backend is chosen then.
    A value mujoco does not know is a RenderUnavailableError naming it, not
    mujoco's RuntimeError at import.
    """
    backend = os.environ.setdefault("MUJOCO_GL", "egl")
    if backend.lower() not in GL_BACKENDS:
        from bagbot.physics.errors import RenderUnavailableError

        raise RenderUnavailableError(
            backend, f"not a backend mujoco knows: one of {', '.join(GL_BACKENDS[:6])}"
        )
    return backend
