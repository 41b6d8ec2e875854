"""A factory that imports its target only when it is called or inspected.

Built-in plugins register drivers, grippers and worlds whose modules load
Pinocchio, pymodbus or MuJoCo. Registering ``LazyFactory("motion.drivers.dry_run",
"DryRunDriver")`` keeps loading the plugin set cheap, while the registry still
sees the target's real signature: an option the target does not take is named
with the ones it does take, not passed on to fail as a Python TypeError.
"""

from __future__ import annotations

import importlib
import inspect
from typing import Any


class LazyFactory:
    """Calls ``module.attr(**kwargs)``; its ``__signature__`` is the target's.

    Args:
        module: Dotted module path of the target.
        attr: Name of the callable (class or function) in that module.
    """

    def __init__(self, module: str, attr: str) -> None:
        self.module = module
        self.attr = attr
        self.__doc__ = f"{module}.{attr}, imported when first used."

    def target(self) -> Any:
        """The callable itself (imports its module)."""
        return getattr(importlib.import_module(self.module), self.attr)

    @property
    def __signature__(self) -> inspect.Signature:
        # inspect.signature() reads this before anything else on a callable object
        return inspect.signature(self.target())

    def __call__(self, **kwargs: Any) -> Any:
        """The target called with ``kwargs``."""
        return self.target()(**kwargs)

    def __repr__(self) -> str:
        return f"LazyFactory({self.module!r}, {self.attr!r})"
