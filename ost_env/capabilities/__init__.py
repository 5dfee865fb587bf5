"""Basic capabilities of a robot: proximity sensing and reactive (motor-schema) navigation."""

from ost_env.capabilities.navigation import SWIRL, approach_point, navigate
from ost_env.capabilities.sensing import (
    DENSE_MAX_PAIRS,
    Neighbours,
    SpatialHash,
    objects_within,
    pairs_within,
)

__all__ = [
    "DENSE_MAX_PAIRS",
    "SWIRL",
    "Neighbours",
    "SpatialHash",
    "approach_point",
    "navigate",
    "objects_within",
    "pairs_within",
]
