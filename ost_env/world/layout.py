"""Partition of the work area into subareas, and each subarea's home point.

In Lin & Hsu's Object-Sorting Task every robot owns one subarea and searches it alone. This
module decides the subareas (:func:`partition`) and the point where each robot starts and waits
once its subarea is searched (:func:`home_point`); the cells its search covers are in
:mod:`ost_env.world.cells`.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

__all__ = ["grid_shape", "home_point", "partition"]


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


def home_point(
    rect: NDArray[np.float64] | tuple[float, float, float, float],
    lane_spacing: float,
    margin: float,
) -> tuple[float, float]:
    """The home point of ``rect``: where its robot starts and where it waits once done.

    It lies near the rect's lower-left corner, ``margin`` in from the short edge along the rect's
    longer side, and ``s / (2k)`` in from the long edge, where ``s`` is the short side and ``k``
    the number of lanes ``lane_spacing`` apart that a lawn-mower path staying ``margin`` off the
    rect's ends would need to view all of it (``R = lane_spacing / 2``, ``h = sqrt(R**2 -
    margin**2)``, ``k = ceil(s / (2h))``). That is where the lane sweep the project used to have
    began; robots still start there so that generated scenes stay what they were.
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
    # A rect shorter than two margins puts home at its middle.
    end_gap = min(float(margin), long_len / 2.0)
    reach = math.sqrt(half * half - end_gap * end_gap)
    k = max(1, math.ceil(short_len / (2.0 * reach) - 1e-12))
    along = long_lo + end_gap
    across = short_lo + short_len * 1.0 / (2.0 * k)
    return (along, across) if horizontal else (across, along)


def _check_sizes(n_robots: int, width: float, height: float) -> None:
    if isinstance(n_robots, bool) or not isinstance(n_robots, int | np.integer) or n_robots < 1:
        raise ValueError(f"n_robots must be an int >= 1, got {n_robots!r}")
    for name, v in (("width", width), ("height", height)):
        if not (math.isfinite(v) and v > 0):
            raise ValueError(f"{name} must be finite and > 0, got {v!r}")
