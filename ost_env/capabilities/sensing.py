"""Proximity sensing: which objects each robot can perceive.

One compiled kernel (:mod:`ost_env.capabilities.jit`) answers for any team size: the sensed
objects are sorted by x once per call and each robot tests only the strip of them within the
widest reach along x (two binary searches), then the exact distance test, so a tick costs
O(M log M + N log M) plus the pairs in the strip, never all pairs.
"""

from __future__ import annotations

from dataclasses import dataclass
from itertools import pairwise

import numpy as np
from numpy.typing import NDArray

from ost_env.capabilities.jit import kernel

__all__ = ["Neighbours", "objects_within"]


@dataclass(frozen=True)
class Neighbours:
    """Compressed rows: the ids seen by query ``i`` are ``indices[indptr[i]:indptr[i + 1]]``.

    Ids in a row are ascending. ``indptr`` has length Q + 1; both are int64.
    """

    indptr: NDArray[np.int64]
    indices: NDArray[np.int64]

    def __len__(self) -> int:
        return len(self.indptr) - 1

    def of(self, i: int) -> NDArray[np.int64]:
        """Ids seen by query ``i`` (a view)."""
        return self.indices[self.indptr[i] : self.indptr[i + 1]]

    def counts(self) -> NDArray[np.int64]:
        """Number of ids seen by each query."""
        return np.diff(self.indptr)

    def to_lists(self) -> list[list[int]]:
        """Plain Python lists, one per query."""
        flat = self.indices.tolist()
        bounds = self.indptr.tolist()
        return [flat[a:b] for a, b in pairwise(bounds)]


def objects_within(
    positions: NDArray[np.float64],
    object_positions: NDArray[np.float64],
    object_radii: NDArray[np.float64],
    radius: float,
    mask: NDArray[np.bool_] | None = None,
) -> Neighbours:
    """For each robot, the ids of the objects it senses, ascending.

    Object k is sensed from position p when ``|p - c_k|^2 <= (radius + r_k)^2`` (its surface is
    within ``radius``) and ``mask[k]`` (e.g. not delivered) holds. Returns :class:`Neighbours`
    with one row per robot.
    """
    pos = np.ascontiguousarray(positions, dtype=np.float64).reshape(-1, 2)
    obj, rad, keep = object_arrays(object_positions, object_radii, mask, "mask")
    indptr, indices = _within(pos, obj, rad, float(radius), keep)
    return Neighbours(indptr=indptr, indices=indices)


def object_arrays(
    positions: NDArray[np.float64],
    radii: NDArray[np.float64],
    mask: NDArray[np.bool_] | None,
    mask_name: str,
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.bool_]]:
    """Objects' centres (M, 2), radii (M,) and mask (M,; all True for None) as the contiguous
    arrays a kernel takes; ValueError (naming ``mask_name`` for the mask) if they disagree."""
    obj = np.ascontiguousarray(positions, dtype=np.float64).reshape(-1, 2)
    rad = np.ascontiguousarray(radii, dtype=np.float64).reshape(-1)
    if len(rad) != len(obj):
        raise ValueError(f"object_radii has {len(rad)} entries for {len(obj)} objects")
    if mask is None:
        return obj, rad, np.ones(len(obj), dtype=np.bool_)
    keep = np.ascontiguousarray(mask, dtype=np.bool_).reshape(-1)
    if keep.shape != (len(obj),):
        raise ValueError(f"{mask_name} must have shape ({len(obj)},), got {keep.shape}")
    return obj, rad, keep


@kernel
def _within(
    pos: NDArray[np.float64],
    obj: NDArray[np.float64],
    rad: NDArray[np.float64],
    radius: float,
    keep: NDArray[np.bool_],
) -> tuple[NDArray[np.int64], NDArray[np.int64]]:
    n = pos.shape[0]
    kept = np.flatnonzero(keep)
    xs_ = np.empty(len(kept))
    for s in range(len(kept)):
        xs_[s] = obj[kept[s], 0]
    order = np.argsort(xs_, kind="mergesort")
    ids = kept[order]
    xs = xs_[order]
    widest = 0.0
    for k in ids:
        if radius + rad[k] > widest:
            widest = radius + rad[k]
    indptr = np.zeros(n + 1, dtype=np.int64)
    indices = np.empty(max(16, 4 * n), dtype=np.int64)
    found = np.empty(len(ids), dtype=np.int64)
    count = 0
    for i in range(n):
        x = pos[i, 0]
        y = pos[i, 1]
        lo = np.searchsorted(xs, x - widest, side="left")
        hi = np.searchsorted(xs, x + widest, side="right")
        c = 0
        for s in range(lo, hi):
            k = ids[s]
            dx = x - obj[k, 0]
            dy = y - obj[k, 1]
            reach = radius + rad[k]
            if dx * dx + dy * dy <= reach * reach:
                found[c] = k
                c += 1
        if c:
            if count + c > len(indices):
                grown = np.empty(2 * (count + c), dtype=np.int64)
                grown[:count] = indices[:count]
                indices = grown
            indices[count : count + c] = np.sort(found[:c])
            count += c
        indptr[i + 1] = count
    return indptr, indices[:count].copy()
