"""bagbot: a KUKA LBR iiwa 14 learns to bag an object, after "Learning to bag with a
simulation-free reinforcement learning framework for robots".

This package composes the three wings (perception, learners, motion) that sit on
the contract in ``plugins``; it holds the configuration, the task, the runner,
the simulated world and the command line.
"""

from importlib import metadata

try:
    __version__ = metadata.version("bagbot")
except metadata.PackageNotFoundError:  # running from a source tree
    __version__ = "0.0.0+unknown"

__all__ = ["__version__"]
