"""A deadlock oracle that looks at the world, not at any protocol's messages.

The system is deadlocked at a tick when every robot is committed to an object (waiting or blocked
at it, helping towards it, or about to carry it), no object is moving, and no committed object has
as many committed robots as it needs: no group can ever complete without some robot giving up its
commitment. An episode *enters* a deadlock when that becomes true and *resolves* it when it stops
being true; a deadlock still in force at the episode's end is *unresolved*.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray


class DeadlockOracle:
    def __init__(self, n_objects: int) -> None:
        self.n_objects = n_objects
        self.deadlocked = False
        self.entered = 0
        self.resolved = 0
        self.ticks = 0  # ticks spent deadlocked

    def update(
        self, committed: NDArray[np.int64], needed: NDArray[np.int64], moving: NDArray[np.bool_]
    ) -> bool:
        """``committed[r]``: object robot r is committed to, or -1. Returns the verdict."""
        now = bool(len(committed)) and bool((committed >= 0).all()) and not bool(moving.any())
        if now:
            counts = np.bincount(committed, minlength=self.n_objects)
            objects = np.unique(committed)
            now = bool((counts[objects] < needed[objects]).all())
        if now and not self.deadlocked:
            self.entered += 1
        elif self.deadlocked and not now:
            self.resolved += 1
        self.deadlocked = now
        self.ticks += int(now)
        return now

    def update_free(self) -> None:
        """The verdict for a tick at which some robot is committed to nothing: not deadlocked."""
        if self.deadlocked:
            self.resolved += 1
            self.deadlocked = False

    @property
    def unresolved(self) -> int:
        return int(self.deadlocked)
