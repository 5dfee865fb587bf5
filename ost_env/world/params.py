"""Physical parameters of the Object-Sorting Task world.

One frozen, keyword-only dataclass holds every number the physical layer needs: the size of the
area, the robots' size, speeds and sensing range, the time step, the objects' size rule and the
tolerances of grasping and delivery, and the gains of the reactive motor schema. Units are metres,
seconds and metres per second. Derived quantities are properties so that nobody re-types them.

Every field has a valid range, :data:`RANGES` (closed intervals), and four rules relate fields:

- a robot moves less than its radius per substep (``speed * dt / substeps < robot_radius``), so
  that no disc jumps through another or through a wall between two solver substeps;
- ``carry_speed <= speed``: holders must keep up with the object they carry (and so a carrying
  group too moves less than a robot radius per substep);
- ``2 * robot_radius < min(area_width, area_height)``: a robot fits in the area;
- ``sensing_radius >= 3 * robot_radius``: the home point (where a robot starts, one robot
  diameter in from a short edge of its subarea and ``s / (2k)`` in from a long edge, see
  :func:`ost_env.world.layout.home_point`) then lies at least a robot radius inside the
  subarea, so no robot starts inside a wall or another robot.

The bounds keep every derived quantity (tick counts, spatial-hash keys) far inside
what the world's arrays and pymunk handle; numpy numbers are accepted and stored as Python
``int`` / ``float``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields
from types import MappingProxyType

import numpy as np

from ost_env.world.cells import REACHED

__all__ = ["RANGES", "PhysicsParams", "check_real"]

_REAL = (int, float, np.integer, np.floating)

RANGES: MappingProxyType[str, tuple[float, float]] = MappingProxyType(
    {
        "area_width": (1.0, 1000.0),
        "area_height": (1.0, 1000.0),
        # Below 5 cm the solver's fixed contact slop (2 mm) is a sizeable share of a robot.
        "robot_radius": (0.05, 5.0),
        "speed": (0.01, 1000.0),
        "carry_speed": (0.01, 1000.0),
        # A robot within REACHED of a coverage cell's centre must still sense the whole cell:
        # the cell's half-diagonal is sensing_radius - REACHED, kept at least 5 cm.
        "sensing_radius": (REACHED + 0.05, 1000.0),
        "dt": (0.001, 10.0),
        "substeps": (1, 100),
        "object_radius_base": (0.01, 100.0),
        "object_radius_per_robot": (0.0, 100.0),
        "grasp_margin": (0.0, 100.0),
        "delivery_tolerance": (0.001, 1000.0),
        "avoid_range": (0.001, 1000.0),
        "avoid_gain": (0.0, 1000.0),
    }
)
"""Valid closed range of every field of :class:`PhysicsParams` (units of the field)."""


def check_real(name: str, value: object, low: float, high: float) -> float:
    """``value`` as a Python float, or ValueError naming ``name`` and the range [low, high]."""
    if isinstance(value, bool | np.bool_) or not isinstance(value, _REAL):
        raise ValueError(f"{name} must be a real number in [{low:g}, {high:g}], got {value!r}")
    try:
        number = float(value)
    except OverflowError:  # an int beyond the float range
        number = math.inf
    if not (math.isfinite(number) and low <= number <= high):
        raise ValueError(f"{name} must be a finite number in [{low:g}, {high:g}], got {value!r}")
    return number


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
        for f in fields(self):
            value = getattr(self, f.name)
            low, high = RANGES[f.name]
            if f.name == "substeps":
                # bool is an int subclass; True would silently mean one substep.
                if (
                    isinstance(value, bool | np.bool_)
                    or not isinstance(value, int | np.integer)
                    or not low <= value <= high
                ):
                    raise ValueError(
                        f"substeps must be an int in [{low:g}, {high:g}], got {value!r}"
                    )
                object.__setattr__(self, f.name, int(value))
                continue
            object.__setattr__(self, f.name, check_real(f.name, value, low, high))
        self._check_relations()

    def _check_relations(self) -> None:
        r = self.robot_radius
        limit = r * self.substeps / self.dt
        if self.speed >= limit:  # carry_speed <= speed keeps carrying below it too
            raise ValueError(
                f"speed must be < robot_radius * substeps / dt = {limit:g} m/s (a robot moves "
                f"less than its radius per physics substep), got {self.speed!r}"
            )
        if self.carry_speed > self.speed:
            raise ValueError(
                f"carry_speed must be <= speed ({self.speed!r}), got {self.carry_speed!r}: "
                "holders could not keep up with the object they carry"
            )
        if 2 * r >= min(self.area_width, self.area_height):
            raise ValueError(
                f"robot_radius must be < half the smaller area side "
                f"({min(self.area_width, self.area_height) / 2!r}), got {r!r}"
            )
        if self.sensing_radius < 3 * r * (1 - 1e-9):  # 3 * 0.05 is 0.15000000000000002
            raise ValueError(
                f"sensing_radius must be >= 3 * robot_radius = {3 * r:g} (the home point, "
                f"where a robot starts, must lie a robot radius inside its subarea), got "
                f"{self.sensing_radius!r}"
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
