"""The coverage grid: cell size bound and maximality, the sweep order, which cells a point sees."""

from __future__ import annotations

import math
from itertools import pairwise

import numpy as np
import pytest

from ost_env.world import REACHED, cell_grid, cell_shape, partition

SHAPES = [
    (10.0, 10.0, 1.5),  # the default subarea
    (20.0 / 7, 20.0, 1.5),  # a strip of N = 7
    (20.0, 20.0 / 3, 1.5),
    (7.5, 4.0, 1.5),
    (10.0, 10.0, 0.9),
    (3.0, 2.0, 3.0),
    (0.54, 20.0, 1.5),
    (1.0, 1.0, 5.0),  # one cell
    (33.3, 12.1, 2.2),
]


@pytest.mark.parametrize(("w", "h", "radius"), SHAPES)
def test_cells_are_sensed_whole_from_within_reach_of_their_centre(
    w: float, h: float, radius: float
) -> None:
    rows, cols = cell_shape(w, h, radius, REACHED)
    grid = cell_grid((1.0, 2.0, 1.0 + w, 2.0 + h), rows, cols)
    rng = np.random.default_rng(0)
    centres = grid.centres()
    for k in range(grid.n):
        x0, y0, x1, y1 = grid.bounds(k)
        # Robot positions on the circle of radius REACHED around the centre and inside it, and
        # points of the cell including its corners: every pair within the sensing radius.
        angles = rng.uniform(0.0, 2 * math.pi, 64)
        scale = np.sqrt(rng.uniform(0.0, 1.0, 64))
        scale[:16] = 1.0
        robots = centres[k] + REACHED * scale[:, None] * np.column_stack(
            (np.cos(angles), np.sin(angles))
        )
        gx, gy = np.meshgrid(np.linspace(x0, x1, 9), np.linspace(y0, y1, 9))
        points = np.column_stack((gx.ravel(), gy.ravel()))
        d = np.hypot(*(robots[:, None, :] - points[None, :, :]).transpose(2, 0, 1))
        assert d.max() <= radius + 1e-12, (k, d.max())


@pytest.mark.parametrize(("w", "h", "radius"), SHAPES)
def test_no_grid_with_fewer_cells_meets_the_bound(w: float, h: float, radius: float) -> None:
    rows, cols = cell_shape(w, h, radius, REACHED)
    limit = 2.0 * (radius - REACHED)
    assert math.hypot(w / cols, h / rows) <= limit
    n = rows * cols
    for r in range(1, n + 1):
        for c in range(1, n // r + 1):
            if r * c < n:
                assert math.hypot(w / c, h / r) > limit, (r, c, rows, cols)


def test_default_subarea_has_a_six_by_six_grid() -> None:
    # 10 m cells of 10/6 m: half-diagonal 1.18 m + 0.3 m <= 1.5 m; 5 per side would give 1.41 m.
    assert cell_shape(10.0, 10.0, 1.5, REACHED) == (6, 6)


def _row_col(k: int, cols: int) -> tuple[int, int]:
    return divmod(k, cols)


@pytest.mark.parametrize(
    "rect", [(0.0, 0.0, 10.0, 10.0), (0.0, 0.0, 20.0, 4.0), (2.0, 0.0, 5.0, 20.0), (0, 0, 9, 1)]
)
def test_sweep_order_is_a_boustrophedon_of_adjacent_cells(rect: tuple[float, ...]) -> None:
    x0, y0, x1, y1 = rect
    rows, cols = cell_shape(x1 - x0, y1 - y0, 1.5, REACHED)
    grid = cell_grid(rect, rows, cols)
    order = grid.order
    assert sorted(order) == list(range(rows * cols))
    assert order[0] == 0  # the lower-left cell, next to the home point
    for a, b in pairwise(order):
        (ra, ca), (rb, cb) = _row_col(a, cols), _row_col(b, cols)
        assert abs(ra - rb) + abs(ca - cb) == 1, (a, b)  # consecutive cells share an edge
    # Lanes run along the longer side: the first lane is the whole bottom row (wide rect) or
    # the whole left column (tall rect).
    lane = cols if x1 - x0 >= y1 - y0 else rows
    first = [_row_col(k, cols) for k in order[:lane]]
    if x1 - x0 >= y1 - y0:
        assert first == [(0, c) for c in range(cols)]
    else:
        assert first == [(r, 0) for r in range(rows)]


def test_every_subarea_of_a_partition_gets_the_same_grid() -> None:
    for n in (3, 6, 7, 9):
        rects = partition(n, 20.0, 20.0)
        shapes = {cell_shape(r[2] - r[0], r[3] - r[1], 1.5, REACHED) for r in rects}
        assert len(shapes) == 1, (n, shapes)
        rows, cols = shapes.pop()
        for rect in rects:
            grid = cell_grid(rect, rows, cols)
            assert grid.xs[0] == rect[0] and grid.xs[-1] == rect[2]
            assert grid.ys[0] == rect[1] and grid.ys[-1] == rect[3]


def test_covered_by_matches_brute_force() -> None:
    rng = np.random.default_rng(1)
    for rect, radius in (((0.0, 0.0, 10.0, 10.0), 1.5), ((3.0, 1.0, 6.0, 15.0), 1.1)):
        rows, cols = cell_shape(rect[2] - rect[0], rect[3] - rect[1], radius, REACHED)
        grid = cell_grid(rect, rows, cols)
        # Each cell's lattice includes its corners, where the farthest point of a cell lies.
        lattices = []
        for k in range(grid.n):
            x0, y0, x1, y1 = grid.bounds(k)
            gx, gy = np.meshgrid(np.linspace(x0, x1, 5), np.linspace(y0, y1, 5))
            lattices.append(np.column_stack((gx.ravel(), gy.ravel())))
        centres = grid.centres()
        points = np.concatenate(
            [
                rng.uniform((rect[0] - 2, rect[1] - 2), (rect[2] + 2, rect[3] + 2), (300, 2)),
                centres + rng.uniform(-0.2, 0.2, centres.shape),  # within REACHED
            ]
        )
        found = 0
        for x, y in points.tolist():
            expected = [
                k
                for k in range(grid.n)
                if np.hypot(lattices[k][:, 0] - x, lattices[k][:, 1] - y).max() <= radius
            ]
            assert grid.covered_by(x, y, radius) == expected, (x, y)
            found += len(expected)
        # Every point within REACHED of a centre sees its cell: the check is not vacuous.
        assert found >= len(centres)


def test_cell_shape_rejects_bad_input() -> None:
    with pytest.raises(ValueError, match="sensing_radius"):
        cell_shape(10.0, 10.0, 0.3, REACHED)
    with pytest.raises(ValueError, match="width"):
        cell_shape(0.0, 10.0, 1.5, REACHED)
    with pytest.raises(ValueError, match="height"):
        cell_shape(10.0, math.inf, 1.5, REACHED)
    with pytest.raises(ValueError, match="too large"):
        cell_shape(1e5, 1e5, 1.5, REACHED)
    with pytest.raises(ValueError, match="rows"):
        cell_grid((0.0, 0.0, 1.0, 1.0), 0, 1)
    with pytest.raises(ValueError, match="rect"):
        cell_grid((0.0, 0.0, -1.0, 1.0), 1, 1)
