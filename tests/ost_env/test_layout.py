"""Area partition, home points, robot starts and the task generator."""

from __future__ import annotations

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


@pytest.mark.parametrize(
    ("rect", "home"),
    [
        # Pinned: the points where robots have always started (the generated scenes depend on
        # them). margin 0.5 in along the longer side; across, half a lane of the k lanes that
        # sqrt(1.5**2 - 0.5**2) = 1.414 m half-width views need: 10 m -> k = 4 -> 1.25 m.
        ((0.0, 0.0, 10.0, 10.0), (0.5, 1.25)),
        ((0.0, 0.0, 4.0, 20.0), (1.0, 0.5)),
        ((3.0, 1.0, 8.0, 21.0), (4.25, 1.5)),
        ((0.0, 0.0, 2.9, 1.0), (0.5, 0.5)),
        ((0.0, 0.0, 0.8, 0.3), (0.4, 0.15)),  # shorter than two margins: the middle
    ],
)
def test_home_point(rect: tuple[float, ...], home: tuple[float, float]) -> None:
    assert home_point(rect, 3.0, 0.5) == pytest.approx(home, abs=1e-12)


def test_home_point_rejects_bad_input() -> None:
    with pytest.raises(ValueError, match="margin"):
        home_point((0, 0, 10, 10), 3.0, 1.5)
    with pytest.raises(ValueError, match="rect"):
        home_point((0, 0, -1, 10), 3.0, 0.5)
    with pytest.raises(ValueError, match="lane_spacing"):
        home_point((0, 0, 1, 10), 0.0, 0.5)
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
