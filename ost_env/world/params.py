"""Physical parameters of the Object-Sorting Task world.

One frozen, keyword-only dataclass holds every number the physical layer needs: the size of the
area, the robots' size, speeds and sensing range, the time step, the objects' size rule and the
tolerances of grasping and delivery, and the gains of the reactive motor schema. Units are metres,
seconds and metres per second. Derived quantities are properties so that nobody re-types them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

import numpy as np

from ost_env.world.cells import REACHED

__all__ = ["PhysicsParams"]

_REAL = (int, float, np.integer, np.floating)


@dataclass(frozen=True, kw_only=True)
class PhysicsParams:
    """Validated physical parameters; every field is checked in ``__post_init__``."""

    area_width: float = 20.0
    """Width of the rectangular work area (m); the area spans x in [0, area_width]."""
    area_height: float = 20.0
    """Height of the work area (m); the area spans y in [0, area_height]."""
    robot_radius: float = 0.25
    """Radius of a (circular) robot (m)."""
    speed: float = 1.0
    """Top speed of a free robot (m/s)."""
    carry_speed: float = 0.5
    """Speed of an object carried by enough robots (m/s)."""
    sensing_radius: float = 1.5
    """A robot senses an object whose surface is within this distance of the robot's centre (m)."""
    dt: float = 0.1
    """Simulated seconds per tick."""
    substeps: int = 4
    """Physics solver substeps per tick."""
    object_radius_base: float = 0.2
    """Radius of an object is ``object_radius_base + object_radius_per_robot * n`` (m)."""
    object_radius_per_robot: float = 0.1
    """Growth of an object's radius per robot it needs (m)."""
    grasp_margin: float = 0.15
    """A robot may grasp an object when the gap between their surfaces is at most this (m)."""
    delivery_tolerance: float = 0.5
    """A carried object is delivered once its centre is this close to its destination (m)."""
    avoid_range: float = 0.8
    """Surface gap below which the motor schema repels a robot from an obstacle (m)."""
    avoid_gain: float = 1.0
    """Repulsion at zero gap, as a multiple of ``speed``."""

    def __post_init__(self) -> None:
        positive = {
            "area_width",
            "area_height",
            "robot_radius",
            "speed",
            "carry_speed",
            "sensing_radius",
            "dt",
            "object_radius_base",
            "delivery_tolerance",
            "avoid_range",
        }
        non_negative = {"object_radius_per_robot", "grasp_margin", "avoid_gain"}
        for f in fields(self):
            value = getattr(self, f.name)
            if f.name == "substeps":
                # bool is an int subclass; True would silently mean one substep.
                if isinstance(value, bool) or not isinstance(value, int) or value < 1:
                    raise ValueError(f"substeps must be an int >= 1, got {value!r}")
                continue
            if isinstance(value, bool) or not isinstance(value, _REAL):
                raise ValueError(f"{f.name} must be a real number, got {value!r}")
            if not math.isfinite(value):
                raise ValueError(f"{f.name} must be finite, got {value!r}")
            if f.name in positive and value <= 0:
                raise ValueError(f"{f.name} must be > 0, got {value!r}")
            if f.name in non_negative and value < 0:
                raise ValueError(f"{f.name} must be >= 0, got {value!r}")
        if self.carry_speed > self.speed:
            raise ValueError(
                f"carry_speed must be <= speed ({self.speed!r}), got {self.carry_speed!r}: "
                "holders could not keep up with the object they carry"
            )
        if 2 * self.robot_radius >= min(self.area_width, self.area_height):
            raise ValueError(
                f"robot_radius must be < half the smaller area side "
                f"({min(self.area_width, self.area_height) / 2!r}), got {self.robot_radius!r}"
            )
        if self.sensing_radius <= REACHED:
            raise ValueError(
                f"sensing_radius must exceed {REACHED!r} m, the distance within which a robot "
                f"counts as at a point (a robot that close to a coverage cell's centre must "
                f"sense the whole cell), got {self.sensing_radius!r}"
            )
        if self.sweep_margin >= self.sensing_radius:
            raise ValueError(
                f"sensing_radius must exceed the sweep margin 2*robot_radius "
                f"({self.sweep_margin!r}), got {self.sensing_radius!r}"
            )

    @property
    def step_length(self) -> float:
        """Distance a free robot at top speed covers in one tick (m)."""
        return self.speed * self.dt

    @property
    def impact_overlap(self) -> float:
        """Largest overlap two colliding bodies may reach (m): the solver integrates positions
        before it resolves contacts, so bodies closing at up to ``2 * speed`` (two robots
        head-on) overlap by at most one substep of that closing before they are pushed apart."""
        return 2.0 * self.speed * self.substep_dt

    @property
    def grip_tolerance(self) -> float:
        """How far a holder may stray from its place around a carried object (m): one substep
        of carrying, the most a contact displaces it before its grip joint pulls it back."""
        return self.carry_speed * self.substep_dt

    @property
    def speed_tolerance(self) -> float:
        """Share by which a free robot's displacement in one tick may exceed ``speed * dt``: the
        solver's overlap correction adds at most ``impact_overlap``, ``2 / substeps`` of it."""
        return self.impact_overlap / self.step_length

    @property
    def carry_speed_tolerance(self) -> float:
        """Share by which a carried group's displacement in one tick may exceed ``carry_speed *
        dt``: the group outweighs every robot, so only its own overlap with what cannot yield
        (one substep of carrying, ``1 / substeps`` of it) is corrected by moving it."""
        return 1.0 / self.substeps

    @property
    def diagonal(self) -> float:
        """Length of the area's diagonal (m): the largest possible distance inside it."""
        return math.hypot(self.area_width, self.area_height)

    @property
    def substep_dt(self) -> float:
        """Seconds per physics substep."""
        return self.dt / self.substeps

    @property
    def lane_spacing(self) -> float:
        """Two sensing radii: lanes this far apart have touching views (fixes the home point)."""
        return 2.0 * self.sensing_radius

    @property
    def sweep_margin(self) -> float:
        """Gap between the home point and the subarea's nearer short edge (m): a robot diameter."""
        return 2.0 * self.robot_radius

    def object_radius(self, n: int) -> float:
        """Radius of an object that needs ``n`` robots to carry it (m)."""
        if isinstance(n, bool | np.bool_) or not isinstance(n, int | np.integer) or n < 1:
            raise ValueError(f"n must be an int >= 1, got {n!r}")
        return self.object_radius_base + self.object_radius_per_robot * int(n)
