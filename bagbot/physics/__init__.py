"""The physics world (``--world mujoco``): the cell, the cube and a cloth bag in MuJoCo.

Needs the ``[physics]`` extra (the ``mujoco`` wheel) and, for the camera, an
offscreen GL backend (EGL or OSMesa); :func:`ensure_gl_backend` picks one when
``MUJOCO_GL`` is unset. See docs/physics-world.md.
"""

from __future__ import annotations

import os
import platform

#: The values of ``MUJOCO_GL`` mujoco takes (it raises at import on any other):
#: the "off" words, the "any" words and glfw, and each system's own backends.
GL_OFF = ("disable", "disabled", "off", "false", "0")
GL_ANY = ("enable", "enabled", "on", "true", "1", "glfw")
GL_BY_SYSTEM = {
    "Linux": ("glx", "egl", "osmesa"),
    "Windows": ("wgl",),
    "Darwin": ("cgl",),
}


def gl_backends(system: str | None = None) -> tuple[str, ...]:
    """The ``MUJOCO_GL`` values mujoco takes on ``system`` (default: this one)."""
    system = platform.system() if system is None else system
    return (*GL_BY_SYSTEM.get(system, ()), *GL_ANY, *GL_OFF)


def ensure_gl_backend() -> str:
    """Set ``MUJOCO_GL`` to ``egl`` when unset or empty (headless rendering); return it.

    Must run before ``mujoco`` is first imported: the backend is chosen then.
    A value mujoco does not take on this system is a RenderUnavailableError
    naming it and the ones it takes, not mujoco's RuntimeError at import.
    """
    value = os.environ.get("MUJOCO_GL", "")
    if not value.strip():
        os.environ["MUJOCO_GL"] = "egl"
        return "egl"
    if value.strip().lower() not in gl_backends():
        from bagbot.physics.errors import RenderUnavailableError

        raise RenderUnavailableError(
            value,
            f"not a backend mujoco takes on {platform.system()}: "
            f"{', '.join(gl_backends())}",
        )
    return value
