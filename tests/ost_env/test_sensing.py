"""Sensing: both search paths agree with a brute-force loop, bit for bit."""

from __future__ import annotations

import numpy as np
import pytest

from ost_env.capabilities import SpatialHash, objects_within, pairs_within


def _brute(pos: np.ndarray, obj: np.ndarray, rad: np.ndarray, radius: float,
           mask: np.ndarray) -> list[list[int]]:  # fmt: skip
    out = []
    for p in pos:
        row = []
        for k, (c, r) in enumerate(zip(obj, rad, strict=True)):
            dx, dy = p[0] - c[0], p[1] - c[1]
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
    # An object on the sensing boundary (up to rounding) catches off-by-epsilon differences.
    if n and m:
        obj[0] = pos[0] + [1.5 + rad[0], 0.0]
    want = _brute(pos, obj, rad, 1.5, mask)
    results = []
    for method in ("dense", "hash", "python", "auto"):
        got = objects_within(pos, obj, rad, 1.5, mask, method=method)
        assert got.to_lists() == want, method
        assert len(got) == n
        results.append(got)
    assert np.array_equal(results[0].indptr, results[1].indptr)
    assert np.array_equal(results[0].indices, results[1].indices)
    hits = sum(len(r) for r in want)
    assert hits == len(results[0].indices)


@pytest.mark.parametrize("seed", range(4))
@pytest.mark.parametrize("n", [0, 1, 2, 30, 300])
def test_pairs_within_matches_brute_force(seed: int, n: int) -> None:
    rng = np.random.default_rng(seed)
    pts = rng.uniform(0, 3.0 * np.sqrt(max(n, 1)), size=(n, 2))
    want = [(i, j) for i in range(n) for j in range(i + 1, n)
            if (pts[i, 0] - pts[j, 0]) ** 2 + (pts[i, 1] - pts[j, 1]) ** 2 <= 1.3**2]  # fmt: skip
    dense = pairs_within(pts, 1.3, method="dense")
    hashed = pairs_within(pts, 1.3, method="hash")
    assert list(zip(*(a.tolist() for a in dense), strict=True)) == want
    assert np.array_equal(dense[0], hashed[0]) and np.array_equal(dense[1], hashed[1])


def test_spatial_hash_candidates_are_superset() -> None:
    rng = np.random.default_rng(0)
    pts = rng.uniform(-3, 10, size=(400, 2))
    q = rng.uniform(-3, 10, size=(50, 2))
    grid = SpatialHash(1.0)
    grid.build(pts)
    qi, pj = grid.candidates(q)
    cand = set(zip(qi.tolist(), pj.tolist(), strict=True))
    d = np.hypot(*(q[:, None] - pts[None]).transpose(2, 0, 1))
    for a, b in zip(*np.nonzero(d <= 1.0), strict=True):
        assert (int(a), int(b)) in cand
    with pytest.raises(ValueError, match="cell_size"):
        SpatialHash(0.0)


def test_bad_method_raises() -> None:
    with pytest.raises(ValueError, match="method"):
        objects_within(np.zeros((1, 2)), np.zeros((1, 2)), np.ones(1), 1.0, method="fast")  # type: ignore[arg-type]
