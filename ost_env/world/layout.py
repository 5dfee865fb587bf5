"""Partition of the work area into subareas, and the sweep path that searches one subarea.

In Lin & Hsu's Object-Sorting Task every robot owns one subarea and searches it alone. This
module decides the subareas (:func:`partition`), the boustrophedon ("lawn-mower") path through a
subarea that brings every point of it within sensing range (:func:`sweep_waypoints`), and the
point where that path starts (:func:`home_point`), which is also where the robot starts.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

__all__ = ["grid_shape", "home_point", "partition", "sweep_waypoints"]


def grid_shape(n_robots: int, width: float, height: float) -> tuple[int, int]:
    """Rows and columns of the grid used by :func:`partition` for ``n_robots`` subareas.

    Among the factor pairs ``rows * cols == n_robots`` it picks the one whose cells are closest to
    square (smallest ``|log(cell_width / cell_height)|``); on a tie, the one with fewer rows. On a
    square area this gives 4 -> 2x2, 6 -> 2x3, 8 -> 2x4, 12 -> 3x4, and for a prime N, N vertical
    strips (1 row, N columns).
    """
    _check_sizes(n_robots, width, height)
    best = (math.inf, 1, n_robots)
    for rows in range(1, n_robots + 1):
        if n_robots % rows:
            continue
        cols = n_robots // rows
        mismatch = abs(math.log((width / cols) / (height / rows)))
        # Round so that float noise cannot break a true tie in favour of more rows.
        key = (round(mismatch, 12), rows, cols)
        best = min(best, key)
    return best[1], best[2]


def partition(n_robots: int, width: float, height: float) -> NDArray[np.float64]:
    """Split the area [0, width] x [0, height] into ``n_robots`` equal, disjoint rectangles.

    The rectangles form the grid of :func:`grid_shape`: equal cells, ordered row by row from the
    bottom-left corner (index = row * cols + col). Rows are bands of y, columns bands of x, so a
    prime number of robots on a square area gets vertical strips. Returns an (N, 4) float64 array
    of ``(x0, y0, x1, y1)``; shared edges are bit-identical, so the cells tile the area exactly.
    """
    rows, cols = grid_shape(n_robots, width, height)
    # Edges computed once and shared by neighbours, so cells abut without float gaps.
    xs = np.linspace(0.0, float(width), cols + 1)
    ys = np.linspace(0.0, float(height), rows + 1)
    rects = np.empty((n_robots, 4), dtype=np.float64)
    for r in range(rows):
        for c in range(cols):
            rects[r * cols + c] = (xs[c], ys[r], xs[c + 1], ys[r + 1])
    return rects


def sweep_waypoints(
    rect: NDArray[np.float64] | tuple[float, float, float, float],
    lane_spacing: float,
    margin: float,
) -> NDArray[np.float64]:
    """Waypoints of a boustrophedon sweep of ``rect`` that views all of it.

    Let ``R = lane_spacing / 2`` be the coverage radius (the caller passes two sensing radii, so R
    is the sensing radius). Lanes run parallel to the rect's longer side and stop ``margin`` short
    of its ends (``margin`` < R; keeps the robot off the edge). To cover the rect's corners, which
    lie ``margin`` beyond a lane end, the lanes are packed a little tighter than ``lane_spacing``:
    with ``h = sqrt(R**2 - margin**2)`` the rect's short side ``s`` gets ``k = ceil(s / (2h))``
    lanes, evenly spaced ``s / k`` apart with the outer lanes ``s / (2k) <= h`` from the edges.
    Every point of the rect is then within R of the polyline. Consecutive lanes run in opposite
    directions and are joined at their ends. Returns a (2k, 2) float64 array (two points per lane).
    """
    x0, y0, x1, y1 = (float(v) for v in rect)
    if not (math.isfinite(x0 + y0 + x1 + y1) and x1 > x0 and y1 > y0):
        raise ValueError(f"rect must be finite (x0, y0, x1, y1) with x1 > x0, y1 > y0, got {rect}")
    half = float(lane_spacing) / 2.0
    if not (math.isfinite(half) and half > 0):
        raise ValueError(f"lane_spacing must be finite and > 0, got {lane_spacing!r}")
    if not (math.isfinite(margin) and 0 <= margin < half):
        raise ValueError(f"margin must be in [0, lane_spacing/2 = {half!r}), got {margin!r}")
    width, height = x1 - x0, y1 - y0
    horizontal = width >= height
    long_lo, long_len, short_lo, short_len = (
        (x0, width, y0, height) if horizontal else (y0, height, x0, width)
    )
    # A lane shorter than two margins shrinks to the midpoint rather than reversing.
    end_gap = min(float(margin), long_len / 2.0)
    reach = math.sqrt(half * half - end_gap * end_gap)
    k = max(1, math.ceil(short_len / (2.0 * reach) - 1e-12))
    lanes = short_lo + short_len * (2.0 * np.arange(k) + 1.0) / (2.0 * k)
    a, b = long_lo + end_gap, long_lo + long_len - end_gap
    pts = np.empty((2 * k, 2), dtype=np.float64)
    starts = np.where(np.arange(k) % 2 == 0, a, b)
    ends = np.where(np.arange(k) % 2 == 0, b, a)
    along, across = (0, 1) if horizontal else (1, 0)
    pts[0::2, along] = starts
    pts[1::2, along] = ends
    pts[0::2, across] = lanes
    pts[1::2, across] = lanes
    return pts


def home_point(
    rect: NDArray[np.float64] | tuple[float, float, float, float],
    lane_spacing: float,
    margin: float,
) -> tuple[float, float]:
    """Start of the sweep of ``rect``: its first waypoint, near the rect's lower-left corner."""
    p = sweep_waypoints(rect, lane_spacing, margin)[0]
    return float(p[0]), float(p[1])


def _check_sizes(n_robots: int, width: float, height: float) -> None:
    if isinstance(n_robots, bool) or not isinstance(n_robots, int | np.integer) or n_robots < 1:
        raise ValueError(f"n_robots must be an int >= 1, got {n_robots!r}")
    for name, v in (("width", width), ("height", height)):
        if not (math.isfinite(v) and v > 0):
            raise ValueError(f"{name} must be finite and > 0, got {v!r}")
