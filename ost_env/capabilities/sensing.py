"""Proximity sensing: which objects (or which other robots) each robot can perceive.

Two interchangeable paths give bit-identical answers: a dense numpy distance matrix, fastest for
a few robots, and a uniform-grid spatial hash whose cost grows with N + M rather than N * M, for
large teams. ``method="auto"`` picks by problem size. Both evaluate the same float expression on
the same candidate pairs, so switching paths never changes a result.
"""

from __future__ import annotations

from bisect import bisect_left, bisect_right
from dataclasses import dataclass
from itertools import pairwise
from typing import Literal

import numpy as np
from numpy.typing import NDArray

__all__ = ["DENSE_MAX_PAIRS", "Neighbours", "SpatialHash", "objects_within", "pairs_within"]

Method = Literal["auto", "dense", "hash", "python"]

DENSE_MAX_PAIRS = 4096
"""``auto`` uses the dense path while (queries x points) is at most this (measured crossover)."""

# The 3 x 3 block of cells around a cell, as offsets of the packed key ix * 2**32 + iy.
_SHIFT = np.int64(1) << np.int64(32)
_BLOCK = np.array([dx * _SHIFT + dy for dx in (-1, 0, 1) for dy in (-1, 0, 1)], dtype=np.int64)
_EMPTY = np.zeros(0, dtype=np.intp)


@dataclass(frozen=True)
class Neighbours:
    """Compressed rows: the ids seen by query ``i`` are ``indices[indptr[i]:indptr[i + 1]]``.

    Ids in a row are ascending. ``indptr`` has length Q + 1; ``indices`` is int64.
    """

    indptr: NDArray[np.intp]
    indices: NDArray[np.intp]

    def __len__(self) -> int:
        return len(self.indptr) - 1

    def of(self, i: int) -> NDArray[np.intp]:
        """Ids seen by query ``i`` (a view)."""
        return self.indices[self.indptr[i] : self.indptr[i + 1]]

    def counts(self) -> NDArray[np.intp]:
        """Number of ids seen by each query."""
        return np.diff(self.indptr)

    def to_lists(self) -> list[list[int]]:
        """Plain Python lists, one per query."""
        flat = self.indices.tolist()
        bounds = self.indptr.tolist()
        return [flat[a:b] for a, b in pairwise(bounds)]


class SpatialHash:
    """Uniform grid of square cells over 2-D points, rebuilt each tick in O(K log K) numpy.

    With ``cell_size`` at least the largest query distance, every point within that distance of
    a query lies in the query's cell or one of its 8 neighbours, so :meth:`candidates` returns a
    superset of the true pairs, which the caller filters exactly.
    """

    def __init__(self, cell_size: float) -> None:
        if not (np.isfinite(cell_size) and cell_size > 0):
            raise ValueError(f"cell_size must be finite and > 0, got {cell_size!r}")
        self.cell_size = float(cell_size)
        self._order = _EMPTY
        self._keys = np.zeros(0, dtype=np.int64)

    def _key(self, points: NDArray[np.float64]) -> NDArray[np.int64]:
        cells = np.floor(points * (1.0 / self.cell_size)).astype(np.int64)
        # Distinct for |iy| < 2**31, far beyond any area divided into sensing-sized cells.
        return cells[:, 0] * _SHIFT + cells[:, 1]

    def build(self, points: NDArray[np.float64]) -> None:
        """Index ``points`` (K, 2); replaces any previous contents."""
        keys = self._key(np.asarray(points, dtype=np.float64).reshape(-1, 2))
        self._order = np.argsort(keys, kind="stable")
        self._keys = keys[self._order]

    def candidates(self, queries: NDArray[np.float64]) -> tuple[NDArray[np.intp], NDArray[np.intp]]:
        """All (query index, point index) pairs whose cells touch; a superset of near pairs."""
        q = np.asarray(queries, dtype=np.float64).reshape(-1, 2)
        if not len(q) or not len(self._keys):
            return _EMPTY, _EMPTY
        wanted = (self._key(q)[:, None] + _BLOCK[None, :]).ravel()
        lo = np.searchsorted(self._keys, wanted, side="left")
        hi = np.searchsorted(self._keys, wanted, side="right")
        count = hi - lo
        total = int(count.sum())
        if not total:
            return _EMPTY, _EMPTY
        qi = np.repeat(np.arange(len(q)).repeat(len(_BLOCK)), count)
        # Expand each [lo, hi) run in one shot: run start minus run offset, plus a global ramp.
        run_start = np.cumsum(count) - count
        slot = np.repeat(lo - run_start, count) + np.arange(total)
        return qi, self._order[slot]


def objects_within(
    positions: NDArray[np.float64],
    object_positions: NDArray[np.float64],
    object_radii: NDArray[np.float64],
    radius: float,
    mask: NDArray[np.bool_] | None = None,
    *,
    method: Method = "auto",
) -> Neighbours:
    """For each robot, the ids of the objects it senses, ascending.

    Object k is sensed from position p when ``|p - c_k| <= radius + r_k`` (its surface is within
    ``radius``) and ``mask[k]`` (e.g. not delivered) holds. Returns :class:`Neighbours` with one
    row per robot.
    """
    pos = np.asarray(positions, dtype=np.float64).reshape(-1, 2)
    obj = np.asarray(object_positions, dtype=np.float64).reshape(-1, 2)
    rad = np.asarray(object_radii, dtype=np.float64).reshape(-1)
    if len(rad) != len(obj):
        raise ValueError(f"object_radii has {len(rad)} entries for {len(obj)} objects")
    reach = radius + rad
    keep = np.ones(len(obj), dtype=bool) if mask is None else np.asarray(mask, dtype=bool)
    if method == "python" or (method == "auto" and len(pos) * len(obj) <= PYTHON_MAX_PAIRS):
        return _within_python(pos, obj, reach, keep)
    if _use_dense(method, len(pos), len(obj)):
        dx = pos[:, None, 0] - obj[None, :, 0]
        dy = pos[:, None, 1] - obj[None, :, 1]
        hit = (dx * dx + dy * dy <= reach * reach) & keep
        rows, cols = np.nonzero(hit)
        return _csr(rows, cols.astype(np.intp), len(pos))
    ids = np.flatnonzero(keep)
    if not len(ids) or not len(pos):
        return _csr(_EMPTY, _EMPTY, len(pos))
    grid = SpatialHash(float(radius + rad[ids].max()))
    grid.build(obj[ids])
    qi, pk = grid.candidates(pos)
    k = ids[pk]
    dx = pos[qi, 0] - obj[k, 0]
    dy = pos[qi, 1] - obj[k, 1]
    hit = dx * dx + dy * dy <= reach[k] * reach[k]
    return _sorted_csr(qi[hit], k[hit], len(pos), len(obj))


def pairs_within(
    points: NDArray[np.float64], cutoff: float, *, method: Method = "auto"
) -> tuple[NDArray[np.intp], NDArray[np.intp]]:
    """Pairs (i, j), i < j, of points whose centre distance is at most ``cutoff``.

    Sorted by i, then j; both paths return identical arrays.
    """
    p = np.asarray(points, dtype=np.float64).reshape(-1, 2)
    n = len(p)
    c2 = cutoff * cutoff
    if _use_dense(method, n, n):
        dx = p[:, None, 0] - p[None, :, 0]
        dy = p[:, None, 1] - p[None, :, 1]
        near = np.triu(dx * dx + dy * dy <= c2, k=1)
        i, j = np.nonzero(near)
        return i.astype(np.intp), j.astype(np.intp)
    if n < 2:
        return _EMPTY, _EMPTY
    grid = SpatialHash(float(cutoff))
    grid.build(p)
    i, j = grid.candidates(p)
    up = i < j
    i, j = i[up], j[up]
    dx = p[i, 0] - p[j, 0]
    dy = p[i, 1] - p[j, 1]
    near = dx * dx + dy * dy <= c2
    key = np.sort(i[near].astype(np.int64) * n + j[near])
    return (key // n).astype(np.intp), (key % n).astype(np.intp)


PYTHON_MAX_PAIRS = 512
"""Up to this many robot-object pairs, ``objects_within`` loops on Python floats: on a few
robots that is cheaper than numpy's per-call overhead, with the same comparisons."""


def _within_python(
    pos: NDArray[np.float64],
    obj: NDArray[np.float64],
    reach: NDArray[np.float64],
    keep: NDArray[np.bool_],
) -> Neighbours:
    # Objects sorted by x: each robot tests only those within the largest reach along x (a
    # superset of its hits), then the same exact comparison as the dense path.
    points = sorted(
        (x, k, y, r * r)
        for k, ((x, y), r, ok) in enumerate(
            zip(obj.tolist(), reach.tolist(), keep.tolist(), strict=True)
        )
        if ok
    )
    xs = [pt[0] for pt in points]
    widest = float(reach.max()) if len(reach) else 0.0
    indptr = [0]
    indices: list[int] = []
    for px, py in pos.tolist():
        lo = bisect_left(xs, px - widest)
        hi = bisect_right(xs, px + widest, lo)
        if hi > lo:
            found = []
            for x, k, y, rr in points[lo:hi]:
                dx, dy = px - x, py - y
                if dx * dx + dy * dy <= rr:
                    found.append(k)
            if found:
                found.sort()
                indices.extend(found)
        indptr.append(len(indices))
    return Neighbours(
        indptr=np.array(indptr, dtype=np.intp), indices=np.array(indices, dtype=np.intp)
    )


def _use_dense(method: Method, n_queries: int, n_points: int) -> bool:
    if method == "dense":
        return True
    if method == "hash":
        return False
    if method == "auto":
        return n_queries * n_points <= DENSE_MAX_PAIRS
    raise ValueError(f"method must be 'auto', 'dense' or 'hash', got {method!r}")


def _csr(rows: NDArray[np.intp], cols: NDArray[np.intp], n_rows: int) -> Neighbours:
    """Rows must already be sorted (row-major order)."""
    indptr = np.zeros(n_rows + 1, dtype=np.intp)
    np.cumsum(np.bincount(rows, minlength=n_rows), out=indptr[1:])
    return Neighbours(indptr=indptr, indices=cols.astype(np.intp, copy=False))


def _sorted_csr(
    rows: NDArray[np.intp], cols: NDArray[np.intp], n_rows: int, n_cols: int
) -> Neighbours:
    key = np.sort(rows.astype(np.int64) * max(n_cols, 1) + cols)
    return _csr((key // max(n_cols, 1)).astype(np.intp), (key % max(n_cols, 1)), n_rows)
