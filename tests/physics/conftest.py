"""The physics tests render offscreen: pick the GL backend before mujoco is imported.

A ``MUJOCO_GL`` that mujoco does not take would make ``import mujoco`` raise
in every test module, so those modules are not collected then, with one
warning that says why (the rest of the suite runs).
"""

import warnings

from bagbot.physics import ensure_gl_backend
from bagbot.physics.errors import RenderUnavailableError

try:
    ensure_gl_backend()
except RenderUnavailableError as exc:
    warnings.warn(f"the physics tests are not collected: {exc}", stacklevel=1)
    collect_ignore_glob = ["test_*.py"]
