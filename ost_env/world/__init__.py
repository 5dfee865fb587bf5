"""Physical layer of the Object-Sorting Task: parameters, area layout, task generator, physics."""

from ost_env.world.generator import MAX_TRIES, ObjectSpec, generate_objects, robot_starts
from ost_env.world.layout import grid_shape, home_point, partition, sweep_waypoints
from ost_env.world.params import PhysicsParams
from ost_env.world.physics import AT_ORIGIN, CARRIED, DELIVERED, World

__all__ = [
    "AT_ORIGIN",
    "CARRIED",
    "DELIVERED",
    "MAX_TRIES",
    "ObjectSpec",
    "PhysicsParams",
    "World",
    "generate_objects",
    "grid_shape",
    "home_point",
    "partition",
    "robot_starts",
    "sweep_waypoints",
]
