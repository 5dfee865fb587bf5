"""Sensing against a brute-force loop over every robot-object pair, and at the radius's edge."""

from __future__ import annotations

import numpy as np
import pytest

from ost_env.capabilities import objects_within


def _brute(pos: np.ndarray, obj: np.ndarray, rad: np.ndarray, radius: float,
           mask: np.ndarray) -> list[list[int]]:  # fmt: skip
    out = []
    for p in pos.tolist():
        row = []
        for k, ((cx, cy), r) in enumerate(zip(obj.tolist(), rad.tolist(), strict=True)):
            dx, dy = p[0] - cx, p[1] - cy
            if mask[k] and dx * dx + dy * dy <= (radius + r) * (radius + r):
                row.append(k)
        out.append(row)
    return out


@pytest.mark.parametrize("seed", range(6))
@pytest.mark.parametrize(("n", "m"), [(1, 1), (8, 8), (5, 0), (0, 5), (64, 200), (256, 512)])
def test_objects_within_matches_brute_force(seed: int, n: int, m: int) -> None:
    rng = np.random.default_rng(seed)
    size = 4.0 * np.sqrt(max(n, m, 1))
    pos = rng.uniform(-0.5, size, size=(n, 2))
    obj = rng.uniform(0.0, size, size=(m, 2))
    rad = rng.uniform(0.2, 0.8, size=m)
    mask = rng.random(m) < 0.8
    if n and m:  # an object on the sensing boundary (up to rounding), one far robot
        obj[0] = pos[0] + [1.5 + rad[0], 0.0]
    if n > 3:
        pos[3] = pos[2]  # two robots in one place see the same
    want = _brute(pos, obj, rad, 1.5, mask)
    got = objects_within(pos, obj, rad, 1.5, mask)
    assert len(got) == n
    assert got.to_lists() == want
    assert got.indptr.tolist() == np.cumsum([0] + [len(r) for r in want]).tolist()
    if n * m >= 64 * 200:
        assert sum(map(len, want)) >= n // 4  # the scene is not trivially empty


def test_sensing_at_the_radius_edge() -> None:
    """An object whose surface is exactly ``radius`` away is sensed; one a hair further is not
    (numbers exact in binary, so the boundary is exact)."""
    pos = np.array([[1.0, 1.0], [10.0, 10.0]])
    edge = 1.0 + 1.5 + 0.5  # radius 1.5, object radius 0.5
    obj = np.array([[edge, 1.0], [np.nextafter(edge, np.inf), 1.0], [10.0, 10.0 - 2.0],
                    [10.0, np.nextafter(8.0, -np.inf)]])  # fmt: skip
    rad = np.array([0.5, 0.5, 0.5, 0.5])
    got = objects_within(pos, obj, rad, 1.5).to_lists()
    assert got == [[0], [2]]
    masked = objects_within(pos, obj, rad, 1.5, np.array([False, True, True, True]))
    assert masked.to_lists() == [[], [2]]


def test_rows_are_ascending_whatever_the_x_order() -> None:
    pos = np.array([[5.0, 5.0]])
    obj = np.array([[5.9, 5.0], [4.1, 5.0], [5.0, 5.5], [5.0, 4.5]])  # ids not in x order
    got = objects_within(pos, obj, np.full(4, 0.3), 1.0)
    assert got.of(0).tolist() == [0, 1, 2, 3]
    assert got.counts().tolist() == [4]


def test_bad_shapes_raise() -> None:
    with pytest.raises(ValueError, match="object_radii"):
        objects_within(np.zeros((1, 2)), np.zeros((2, 2)), np.ones(1), 1.0)
    with pytest.raises(ValueError, match="mask"):
        objects_within(np.zeros((1, 2)), np.zeros((2, 2)), np.ones(2), 1.0, np.ones(3, bool))
