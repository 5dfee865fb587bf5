"""Compiled per-tick kernels: numba's nopython mode, cached on disk.

A kernel is a plain function on numpy arrays and floats, compiled on its first call in a process
and cached beside its module (or in numba's user cache where that is read-only), so a later
process loads it instead of compiling. IEEE semantics are kept (no ``fastmath``): a kernel gives
the same bits in every process on a machine, which the env's determinism needs.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import TypeVar, cast

import numba

__all__ = ["kernel"]

F = TypeVar("F", bound=Callable[..., object])


def kernel(function: F) -> F:
    """Compile ``function`` with numba (nopython, cached, numpy's float error model)."""
    return cast(F, numba.njit(cache=True, nogil=True, error_model="numpy")(function))
