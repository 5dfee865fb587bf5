"""Area partition, sweep coverage, robot starts and the task generator."""

from __future__ import annotations

from itertools import pairwise

import numpy as np
import pytest

from ost_env.world import (
    ObjectSpec,
    PhysicsParams,
    generate_objects,
    grid_shape,
    home_point,
    partition,
    robot_starts,
    sweep_waypoints,
)

SIZES = [*range(1, 13), 37]


@pytest.mark.parametrize("n", SIZES)
@pytest.mark.parametrize(("w", "h"), [(20.0, 20.0), (30.0, 12.0)])
def test_partition_equal_disjoint_covering(n: int, w: float, h: float) -> None:
    rects = partition(n, w, h)
    assert rects.shape == (n, 4)
    areas = (rects[:, 2] - rects[:, 0]) * (rects[:, 3] - rects[:, 1])
    np.testing.assert_allclose(areas, w * h / n, rtol=1e-12)
    assert areas.sum() == pytest.approx(w * h, rel=1e-12)
    # Equal areas that sum to the whole and never overlap must tile the area.
    for a in range(n):
        for b in range(a + 1, n):
            ox = min(rects[a, 2], rects[b, 2]) - max(rects[a, 0], rects[b, 0])
            oy = min(rects[a, 3], rects[b, 3]) - max(rects[a, 1], rects[b, 1])
            assert ox <= 0 or oy <= 0, (a, b)
    assert rects[:, [0, 1]].min() == 0.0
    assert rects[:, 2].max() == w and rects[:, 3].max() == h


def test_grid_shapes_on_square_area() -> None:
    assert grid_shape(4, 20, 20) == (2, 2)
    assert grid_shape(6, 20, 20) == (2, 3)
    assert grid_shape(8, 20, 20) == (2, 4)
    assert grid_shape(9, 20, 20) == (3, 3)
    assert grid_shape(5, 20, 20) == (1, 5)  # primes: vertical strips
    assert grid_shape(7, 20, 20) == (1, 7)
    assert grid_shape(2, 10, 40) == (2, 1)  # a tall area is cut across its height


def _dist_to_polyline(points: np.ndarray, path: np.ndarray) -> np.ndarray:
    best = np.full(len(points), np.inf)
    for a, b in pairwise(path):
        ab = b - a
        t = np.clip(((points - a) @ ab) / max(ab @ ab, 1e-300), 0.0, 1.0)
        proj = a + t[:, None] * ab
        best = np.minimum(best, np.hypot(*(points - proj).T))
    if len(path) == 1:
        best = np.hypot(*(points - path[0]).T)
    return best


@pytest.mark.parametrize(
    "rect",
    [(0.0, 0.0, 10.0, 10.0), (0.0, 0.0, 20.0 / 37, 20.0), (3.0, 1.0, 8.0, 21.0), (0, 0, 2.9, 1.0)],
)
@pytest.mark.parametrize("margin", [0.0, 0.5, 1.2])
def test_sweep_covers_every_point(rect: tuple[float, ...], margin: float) -> None:
    radius = 1.5
    path = sweep_waypoints(rect, 2 * radius, margin)
    x0, y0, x1, y1 = rect
    gx, gy = np.meshgrid(np.linspace(x0, x1, 161), np.linspace(y0, y1, 161))
    pts = np.column_stack((gx.ravel(), gy.ravel()))
    assert _dist_to_polyline(pts, path).max() <= radius + 1e-9
    # Waypoints stay inside the rect, lanes run along its longer side.
    assert (path[:, 0] >= x0).all() and (path[:, 0] <= x1).all()
    assert (path[:, 1] >= y0).all() and (path[:, 1] <= y1).all()
    along = 0 if (x1 - x0) >= (y1 - y0) else 1
    assert np.allclose(path[0::2, 1 - along], path[1::2, 1 - along])


def test_sweep_rejects_bad_input() -> None:
    with pytest.raises(ValueError, match="margin"):
        sweep_waypoints((0, 0, 10, 10), 3.0, 1.5)
    with pytest.raises(ValueError, match="rect"):
        sweep_waypoints((0, 0, -1, 10), 3.0, 0.5)
    with pytest.raises(ValueError, match="n_robots"):
        partition(0, 20, 20)


def test_robot_starts_are_home_points_inside_own_subarea() -> None:
    p = PhysicsParams()
    rects = partition(6, p.area_width, p.area_height)
    starts = robot_starts(p, rects)
    for (x, y), rect in zip(starts, rects, strict=True):
        assert (x, y) == home_point(rect, p.lane_spacing, p.sweep_margin)
        assert rect[0] < x < rect[2] and rect[1] < y < rect[3]


def _check_task(objs: list[ObjectSpec], p: PhysicsParams, starts: np.ndarray, n_max: int) -> None:
    rr = p.robot_radius
    for i, o in enumerate(objs):
        r = p.object_radius(o.n_required)
        assert 1 <= o.n_required <= n_max
        for x, size in zip(o.location, (p.area_width, p.area_height), strict=True):
            assert r + 2 * rr <= x <= size - r - 2 * rr
        assert (np.hypot(*(starts - o.location).T) >= r + 3 * rr).all()
        for o2 in objs[i + 1 :]:
            gap = np.hypot(*np.subtract(o.location, o2.location))
            assert gap >= r + p.object_radius(o2.n_required) + 4 * rr


def test_generator_respects_spacing_and_is_seeded() -> None:
    p = PhysicsParams()
    starts = robot_starts(p, partition(8, p.area_width, p.area_height))
    objs = generate_objects(np.random.default_rng(3), 20, 4, p, starts)
    _check_task(objs, p, starts, 4)
    assert {o.n_required for o in objs} == {1, 2, 3, 4}
    again = generate_objects(np.random.default_rng(3), 20, 4, p, starts)
    assert objs == again
    for o in objs:
        assert np.hypot(*np.subtract(o.location, o.destination)) > 2 * p.delivery_tolerance


def test_depots_are_shared_per_kind_on_bottom_strip() -> None:
    p = PhysicsParams()
    starts = robot_starts(p, partition(4, p.area_width, p.area_height))
    objs = generate_objects(np.random.default_rng(0), 15, 3, p, starts, depots=True)
    _check_task(objs, p, starts, 3)
    depot: dict[int, tuple[float, float]] = {}
    for o in objs:
        assert depot.setdefault(o.n_required, o.destination) == o.destination
        assert o.destination[1] < 2.0
    assert len(set(depot.values())) == len(depot)


def test_generator_raises_when_crowded() -> None:
    p = PhysicsParams(area_width=4.0, area_height=4.0)
    with pytest.raises(ValueError, match="crowded"):
        generate_objects(np.random.default_rng(0), 50, 2, p, np.zeros((0, 2)))
    with pytest.raises(ValueError, match="n_max"):
        generate_objects(np.random.default_rng(0), 1, 0, p, np.zeros((0, 2)))


def test_object_spec_validation() -> None:
    with pytest.raises(ValueError, match="n_required"):
        ObjectSpec(location=(1.0, 1.0), destination=(2.0, 2.0), n_required=0)
    with pytest.raises(ValueError, match="location"):
        ObjectSpec(location=(float("nan"), 1.0), destination=(2.0, 2.0), n_required=1)
