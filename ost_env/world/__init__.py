"""Physical layer of the Object-Sorting Task: parameters, area layout, task generator, physics."""

from ost_env.world.cells import REACHED, CellGrid, cell_grid, cell_shape
from ost_env.world.generator import MAX_TRIES, ObjectSpec, generate_objects, robot_starts
from ost_env.world.layout import grid_shape, home_point, partition
from ost_env.world.params import PhysicsParams
from ost_env.world.physics import AT_ORIGIN, CARRIED, DELIVERED, World

__all__ = [
    "AT_ORIGIN",
    "CARRIED",
    "DELIVERED",
    "MAX_TRIES",
    "REACHED",
    "CellGrid",
    "ObjectSpec",
    "PhysicsParams",
    "World",
    "cell_grid",
    "cell_shape",
    "generate_objects",
    "grid_shape",
    "home_point",
    "partition",
    "robot_starts",
]
