"""The coverage grid of a subarea: square-ish cells, each small enough to be sensed whole.

Every robot's subarea is cut into the same ``rows x cols`` grid (:func:`cell_shape`). A cell is as
large as it can be while a robot whose centre is within ``reach`` of the cell's centre still has
every point of the cell within ``sensing_radius``: its half-diagonal is at most
``sensing_radius - reach``. Cells are numbered row-major inside their own rect (``k = row * cols +
col``, row 0 at the bottom, column 0 at the left), like the subareas of
:func:`ost_env.world.layout.partition`. :attr:`CellGrid.order` is the paper's exhaustive sweep:
a boustrophedon through the cells, rows along the rect's longer side, alternating direction,
starting in the lower-left cell; consecutive cells in it share an edge.

The module is geometry only: which cells a robot at a point sees whole
(:meth:`CellGrid.covered_by`); the search module keeps which ones are covered.
"""

from __future__ import annotations

import math
from bisect import bisect_left, bisect_right
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

__all__ = ["MAX_CELLS", "REACHED", "CellGrid", "cell_grid", "cell_shape"]

REACHED = 0.3
"""A point (a cell's centre, the home or the resume point) counts as reached within this (m)."""

MAX_CELLS = 1_000_000
"""Most cells all subareas together may have (coverage is kept as one byte per cell)."""

# Cells are chosen with this relative slack below the exact bound, so that the ulp-level
# differences between the cells that np.linspace cuts can never push one over it.
_SLACK = 1e-12


def cell_shape(width: float, height: float, sensing_radius: float, reach: float) -> tuple[int, int]:
    """``(rows, cols)`` of the fewest cells of a ``width x height`` rect whose half-diagonal
    ``hypot(width / cols, height / rows) / 2`` is at most ``sensing_radius - reach``.

    Fewest cells means largest cells. Among shapes with as few cells, the most square one
    (smallest ``|log(cell_width / cell_height)|``), then the one with fewer rows.
    """
    for name, v in (("width", width), ("height", height)):
        if not (math.isfinite(v) and v > 0):
            raise ValueError(f"{name} must be finite and > 0, got {v!r}")
    if not (math.isfinite(reach) and reach >= 0):
        raise ValueError(f"reach must be finite and >= 0, got {reach!r}")
    if not (math.isfinite(sensing_radius) and sensing_radius > reach):
        raise ValueError(
            f"sensing_radius must be finite and > {reach!r} m (a robot that close to a cell's "
            f"centre must still sense the whole cell), got {sensing_radius!r}"
        )
    diagonal = 2.0 * (sensing_radius - reach) * (1.0 - _SLACK)
    # Rows can never be fewer than with cells of the full diagonal's height; the square cell
    # shape bounds the count, so it bounds the columns worth trying too.
    side = diagonal / math.sqrt(2.0)
    square = math.ceil(width / side) * math.ceil(height / side)
    if square > MAX_CELLS:
        raise ValueError(
            f"a {width!r} x {height!r} m subarea would need about {square} cells of "
            f"{side:.3g} m (at most {MAX_CELLS}): the subarea is too large for sensing_radius "
            f"{sensing_radius!r}"
        )
    min_rows = max(1, math.ceil(height / diagonal))
    best = (square, math.inf, 0, 0)  # beaten by the square shape itself, which is a candidate
    for cols in range(max(1, math.ceil(width / diagonal)), square // min_rows + 1):
        cw = width / cols
        if cw >= diagonal:
            continue
        rows = max(1, math.ceil(height / math.sqrt(diagonal * diagonal - cw * cw)))
        while math.hypot(cw, height / rows) > diagonal:  # float rounding of the ceil above
            rows += 1
        key = (rows * cols, round(abs(math.log(cw / (height / rows))), 12), rows, cols)
        best = min(best, key)
    return best[2], best[3]


@dataclass(frozen=True)
class CellGrid:
    """The cells of one rect: edges, centres and the boustrophedon sweep order."""

    rows: int
    cols: int
    xs: tuple[float, ...]
    """``cols + 1`` x edges, ascending, the rect's own x0 and x1 at the ends."""
    ys: tuple[float, ...]
    """``rows + 1`` y edges."""
    order: tuple[int, ...]
    """Every local cell index once, in the order of the exhaustive sweep."""

    @property
    def n(self) -> int:
        return self.rows * self.cols

    def bounds(self, k: int) -> tuple[float, float, float, float]:
        """``(x0, y0, x1, y1)`` of cell ``k``."""
        row, col = divmod(k, self.cols)
        return self.xs[col], self.ys[row], self.xs[col + 1], self.ys[row + 1]

    def centre(self, k: int) -> tuple[float, float]:
        """The centre of cell ``k`` (the same floats as :meth:`centres`)."""
        row, col = divmod(k, self.cols)
        xs, ys = self.xs, self.ys
        return (xs[col] + xs[col + 1]) / 2.0, (ys[row] + ys[row + 1]) / 2.0

    def centres(self) -> NDArray[np.float64]:
        """(n, 2) float64: the centre of every cell, by local index."""
        xs, ys = np.asarray(self.xs), np.asarray(self.ys)
        cx = (xs[:-1] + xs[1:]) / 2.0
        cy = (ys[:-1] + ys[1:]) / 2.0
        out = np.empty((self.rows, self.cols, 2), dtype=np.float64)
        out[:, :, 0] = cx[None, :]
        out[:, :, 1] = cy[:, None]
        return out.reshape(self.n, 2)

    def covered_by(self, x: float, y: float, radius: float) -> list[int]:
        """Local indices of the cells every point of which is within ``radius`` of ``(x, y)``.

        Only cells inside the box ``(x, y) +- radius`` can qualify, found by bisection on the
        edges; each is then checked at its farthest corner (a disc is convex, so the corners
        decide). The cost is that of the few cells near the point, whatever the grid's size.
        """
        xs, ys = self.xs, self.ys
        c0 = bisect_left(xs, x - radius)
        c1 = bisect_right(xs, x + radius) - 1  # cells c0 .. c1 - 1 lie inside the x-range
        if c1 <= c0:
            return []
        r0 = bisect_left(ys, y - radius)
        r1 = bisect_right(ys, y + radius) - 1
        out: list[int] = []
        cols = self.cols
        for row in range(r0, r1):
            dy = max(y - ys[row], ys[row + 1] - y)
            for col in range(c0, c1):
                dx = max(x - xs[col], xs[col + 1] - x)
                if math.hypot(dx, dy) <= radius:
                    out.append(row * cols + col)
        return out


def cell_grid(
    rect: NDArray[np.float64] | tuple[float, float, float, float], rows: int, cols: int
) -> CellGrid:
    """The ``rows x cols`` grid of ``rect`` and its sweep order (see the module docstring)."""
    x0, y0, x1, y1 = (float(v) for v in rect)
    if not (math.isfinite(x0 + y0 + x1 + y1) and x1 > x0 and y1 > y0):
        raise ValueError(f"rect must be finite (x0, y0, x1, y1) with x1 > x0, y1 > y0, got {rect}")
    for name, v in (("rows", rows), ("cols", cols)):
        if isinstance(v, bool) or not isinstance(v, int) or v < 1:
            raise ValueError(f"{name} must be an int >= 1, got {v!r}")
    # Edges as partition() makes them: shared between neighbours, the rect's own at the ends.
    xs = tuple(np.linspace(x0, x1, cols + 1).tolist())
    ys = tuple(np.linspace(y0, y1, rows + 1).tolist())
    order: list[int] = []
    if x1 - x0 >= y1 - y0:  # rows of cells run along x
        for row in range(rows):
            cs = range(cols) if row % 2 == 0 else range(cols - 1, -1, -1)
            order.extend(row * cols + c for c in cs)
    else:  # a tall rect: the sweep runs up and down its columns
        for col in range(cols):
            rs = range(rows) if col % 2 == 0 else range(rows - 1, -1, -1)
            order.extend(r * cols + col for r in rs)
    return CellGrid(rows, cols, xs, ys, tuple(order))
