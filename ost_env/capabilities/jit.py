"""Compiled per-tick kernels: numba's nopython mode, cached on disk.

A kernel is a plain function on numpy arrays and floats, compiled on its first call in a process
and cached beside its module (or in numba's user cache where that is read-only), so a later
process loads it instead of compiling. Where numba finds no writable place for its cache (a
read-only install without a writable home; ``NUMBA_CACHE_DIR`` names one), the kernels are
compiled in every process instead, with a warning. IEEE semantics are kept (no ``fastmath``): a
kernel gives the same bits in every process on a machine, which the env's determinism needs.
"""

from __future__ import annotations

import warnings
from collections.abc import Callable, Hashable, Sequence
from typing import TypeVar, cast

import numba
import numpy as np
from numpy.typing import NDArray

__all__ = ["kernel", "scalars"]

F = TypeVar("F", bound=Callable[..., object])

_warned = False


def kernel(function: F) -> F:
    """Compile ``function`` with numba (nopython, cached, numpy's float error model)."""
    global _warned
    try:
        compiled = numba.njit(cache=True, nogil=True, error_model="numpy")(function)
    except RuntimeError as exc:  # numba: "cannot cache function ...: no locator available"
        if "no locator available" not in str(exc):
            raise
        if not _warned:
            _warned = True
            warnings.warn(
                "ost_env: numba has no writable cache directory, so its kernels are compiled in "
                "every process (~25 s); set NUMBA_CACHE_DIR to a writable directory",
                RuntimeWarning,
                stacklevel=2,
            )
        compiled = numba.njit(nogil=True, error_model="numpy")(function)
    return cast(F, compiled)


_SCALARS: dict[tuple[int, Hashable], tuple[object, NDArray[np.float64]]] = {}


def scalars(
    owner: object, key: Hashable, values: Callable[[], Sequence[float]]
) -> NDArray[np.float64]:
    """A kernel's scalar arguments as one float64 array (numba's dispatch costs per argument),
    built by ``values()`` once per ``owner`` (e.g. a PhysicsParams) and ``key``. The cache holds
    the owner, so its id cannot be reused by another object while the entry lives."""
    slot = (id(owner), key)
    found = _SCALARS.get(slot)
    if found is None:
        if len(_SCALARS) > 256:
            _SCALARS.clear()
        found = _SCALARS[slot] = (owner, np.array(values(), dtype=np.float64))
    return found[1]
