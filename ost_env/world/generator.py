"""Task generator: where the objects lie, how many robots each needs, and where it must go.

Everything random is drawn from the ``np.random.Generator`` the caller passes, so a task is a
pure function of that generator's state. Placement is rejection sampling with a bounded number of
tries; a task that does not fit raises ``ValueError`` instead of looping.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ost_env.world.layout import home_point
from ost_env.world.params import PhysicsParams

__all__ = ["MAX_TRIES", "ObjectSpec", "generate_objects", "robot_starts"]

MAX_TRIES = 2000
"""Rejection-sampling draws allowed per object before the area is declared too crowded."""


@dataclass(frozen=True)
class ObjectSpec:
    """One object of the task: where it lies, where it must go, how many robots carry it."""

    location: tuple[float, float]
    destination: tuple[float, float]
    n_required: int

    def __post_init__(self) -> None:
        n = self.n_required
        if isinstance(n, bool) or not isinstance(n, int | np.integer) or n < 1:
            raise ValueError(f"n_required must be an int >= 1, got {n!r}")
        for name in ("location", "destination"):
            point = getattr(self, name)
            if len(point) != 2 or not all(math.isfinite(float(v)) for v in point):
                raise ValueError(f"{name} must be two finite coordinates, got {point!r}")


def robot_starts(params: PhysicsParams, rects: NDArray[np.float64]) -> NDArray[np.float64]:
    """Start positions, (N, 2): robot i starts at the home point of its own subarea ``rects[i]``."""
    rects = np.asarray(rects, dtype=np.float64)
    if rects.ndim != 2 or rects.shape[1] != 4:
        raise ValueError(f"rects must have shape (N, 4), got {rects.shape}")
    starts = np.empty((len(rects), 2), dtype=np.float64)
    for i, rect in enumerate(rects):
        starts[i] = home_point(rect, params.lane_spacing, params.sweep_margin)
    return starts


def generate_objects(
    rng: np.random.Generator,
    n_objects: int,
    n_max: int,
    params: PhysicsParams,
    robot_starts: NDArray[np.float64],
    depots: bool = False,
) -> list[ObjectSpec]:
    """Draw ``n_objects`` objects for a task.

    - ``n_required`` is uniform in 1..``n_max``; the radius follows ``params.object_radius``.
    - Locations are uniform over the area, kept ``radius + 2 * robot_radius`` from the walls, at
      least ``r_i + r_j + 2 * robot_diameter`` (centre distance) from every other object, so that
      robots fit around both, and ``r_i + 3 * robot_radius`` from every robot start.
    - Destinations: with ``depots=False`` uniform points with the same wall clearance and more
      than ``2 * delivery_tolerance`` from the object's own location (a task that is delivered
      before it starts teaches nothing). With ``depots=True`` all objects needing n robots share
      one depot, on the strip along the bottom edge; the depots of n = 1..n_max are spread evenly
      along it. Destinations may overlap one another: delivered objects stop colliding.
    - No object rests where another must be delivered: every destination keeps the spacing of
      two locations (``r_i + r_j + 2 * robot_diameter``) from every other object's location,
      so a carried group fits at its destination (a resting object is an obstacle it cannot
      pass). With depots this holds for every depot and the radius of the objects bound there.
    """
    if isinstance(n_objects, bool) or not isinstance(n_objects, int | np.integer) or n_objects < 0:
        raise ValueError(f"n_objects must be an int >= 0, got {n_objects!r}")
    if isinstance(n_max, bool) or not isinstance(n_max, int | np.integer) or n_max < 1:
        raise ValueError(f"n_max must be an int >= 1, got {n_max!r}")
    starts = np.asarray(robot_starts, dtype=np.float64).reshape(-1, 2)
    w, h = params.area_width, params.area_height
    rr = params.robot_radius
    clearance = params.object_radius(int(n_max)) + 2 * rr
    if 2 * clearance >= min(w, h):
        raise ValueError(
            f"n_max={n_max!r} makes objects too large for a {w} x {h} area "
            f"(an object with wall clearance needs {2 * clearance:.3f} m)"
        )

    ns = rng.integers(1, int(n_max) + 1, size=int(n_objects))
    radii = [params.object_radius(int(n)) for n in ns]
    locations: list[tuple[float, float]] = []
    # With depots the destinations are known before the locations: (x, y, radius bound there).
    depot_discs = (
        [(*_depot(n, int(n_max), params), params.object_radius(n)) for n in range(1, n_max + 1)]
        if depots
        else []
    )
    for i, r in enumerate(radii):
        c = r + 2 * rr
        for _ in range(MAX_TRIES):
            x, y = rng.uniform((c, c), (w - c, h - c))
            if _fits(x, y, r, locations, radii, starts, rr) and _clear(x, y, r, depot_discs, rr):
                locations.append((float(x), float(y)))
                break
        else:
            raise ValueError(
                f"could not place object {i} of {n_objects} in {MAX_TRIES} tries: the "
                f"{w} x {h} area is too crowded (fewer objects, smaller n_max or a larger area)"
            )

    destinations: list[tuple[float, float]] = []
    if depots:
        for n in ns:
            destinations.append(_depot(int(n), int(n_max), params))
    else:
        for i, (r, loc) in enumerate(zip(radii, locations, strict=True)):
            c = r + 2 * rr
            for _ in range(MAX_TRIES):
                x, y = rng.uniform((c, c), (w - c, h - c))
                others = [
                    (*q, qr)
                    for k, (q, qr) in enumerate(zip(locations, radii, strict=True))
                    if k != i
                ]
                far = math.hypot(x - loc[0], y - loc[1]) > 2 * params.delivery_tolerance
                if far and _clear(x, y, r, others, rr):
                    destinations.append((float(x), float(y)))
                    break
            else:
                raise ValueError(f"could not draw a destination for object {i}: area too small")
    return [
        ObjectSpec(location=loc, destination=dst, n_required=int(n))
        for loc, dst, n in zip(locations, destinations, ns, strict=True)
    ]


def _fits(
    x: float,
    y: float,
    r: float,
    placed: Sequence[tuple[float, float]],
    radii: Sequence[float],
    starts: NDArray[np.float64],
    rr: float,
) -> bool:
    robot_d = 2 * rr
    for (px, py), pr in zip(placed, radii, strict=False):
        if math.hypot(x - px, y - py) < r + pr + 2 * robot_d:
            return False
    if len(starts):
        d = np.hypot(starts[:, 0] - x, starts[:, 1] - y)
        if bool((d < r + rr + robot_d).any()):
            return False
    return True


def _clear(
    x: float, y: float, r: float, discs: Sequence[tuple[float, float, float]], rr: float
) -> bool:
    """Whether a disc of radius ``r`` at (x, y) keeps the spacing of two object locations
    (radii plus two robot diameters) from every (x, y, radius) in ``discs``."""
    return all(math.hypot(x - qx, y - qy) >= r + qr + 4 * rr for qx, qy, qr in discs)


def _depot(n: int, n_max: int, params: PhysicsParams) -> tuple[float, float]:
    """Depot of objects needing ``n`` robots: evenly along the bottom edge, clear of the walls."""
    c = params.object_radius(n) + 2 * params.robot_radius
    x = params.area_width * (n - 0.5) / n_max
    return float(min(max(x, c), params.area_width - c)), float(c)
