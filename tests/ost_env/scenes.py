"""Hand-built scenes shared by the env tests."""

from __future__ import annotations

from ost_env.config import OSTConfig
from ost_env.world.generator import ObjectSpec, robot_starts
from ost_env.world.layout import partition


def _starts(n_robots: int, n_max: int) -> list[tuple[float, float]]:
    """The robots' start positions of the default area with ``n_robots`` robots."""
    params = OSTConfig(n_robots=n_robots, n_max=n_max).physics
    starts = robot_starts(params, partition(n_robots, params.area_width, params.area_height))
    return [(float(x), float(y)) for x, y in starts]


def twin_deadlock() -> list[ObjectSpec]:
    """N = 2: one object needing 2 robots right beside each robot's start, so that both robots
    find theirs on the first tick and wait for help at the same time (the smallest deadlock)."""
    return [ObjectSpec((x + 1.0, y + 0.6), (x + 1.0, 15.0), 2) for x, y in _starts(2, 2)]


def two_incomplete_groups() -> list[ObjectSpec]:
    """N = 3: robots 0 and 1 each find an object needing all 3 robots on their first ticks;
    robot 2 helps one of them, and both groups stay incomplete."""
    return [ObjectSpec((x + 1.0, y + 0.8), (x + 1.0, 15.0), 3) for x, y in _starts(3, 3)[:2]]


def owner_on_its_way() -> list[ObjectSpec]:
    """N = 2, two objects needing 2 robots: o0 right beside robot 0's start, o1 1.4 m from
    robot 1's (inside the sensing radius), so robot 1 senses it on its first tick and takes
    about ten ticks to reach it."""
    (x0, y0), (x1, y1) = _starts(2, 2)
    return [
        ObjectSpec((x0 + 1.0, y0 + 0.6), (x0 + 1.0, 15.0), 2),
        ObjectSpec((x1 + 1.3, y1 + 0.6), (x1 + 1.3, 15.0), 2),
    ]
