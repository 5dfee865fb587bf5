"""Basic capabilities of a robot: proximity sensing and reactive (motor-schema) navigation."""

from ost_env.capabilities.navigation import SWIRL, approach_point, navigate
from ost_env.capabilities.sensing import Neighbours, objects_within

__all__ = ["SWIRL", "Neighbours", "approach_point", "navigate", "objects_within"]
