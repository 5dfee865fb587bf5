"""A deadlock oracle that looks at the world and the channel, not at any protocol's rules.

The *verdict* at a tick is "deadlocked" when every robot is committed to an object (waiting or
blocked at it, helping towards it, or about to carry it), no object is moving, and no committed
object has as many committed robots as it needs: no group can complete without some robot
giving up its commitment.

A verdict is not yet a deadlock: a message already on its way (a reject that frees a helper, an
accept) may end it a tick later. So a verdict is *confirmed*, and the episode *enters* a
deadlock, at the first tick at which both hold:

- the verdict has held for more than the message round trip, ``2 x latency`` ticks
  (consecutively), so that a message delivered while it began has had its answer delivered too;
- no message is in flight on the channel. Every robot is committed while the verdict holds, so
  any message could be the one that makes its receiver give up; the oracle does not read the
  protocol to tell which. (A protocol that keeps a message in flight on every tick therefore
  never confirms one; the shipped scripts send only on events and timeouts, and the stall
  detector, ``ost_env.stalls``, sees a standstill whatever is in flight.)

A confirmed deadlock counts from the tick its verdict began (``ticks``); it is *resolved* when
the verdict stops holding, and *unresolved* if it holds at the episode's end. A verdict that ends
before it is confirmed is *transient*: counted in ``transient``, never in ``entered``.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from ost_env.channel import Channel


class DeadlockOracle:
    def __init__(self, n_objects: int, channel: Channel) -> None:
        self.n_objects = n_objects
        self.channel = channel
        self.round_trip = 2 * channel.latency
        self.verdict = False  # this tick's verdict, confirmed or not
        self.held = 0  # consecutive ticks the verdict has held
        self.deadlocked = False  # a confirmed deadlock is in force
        self.entered = 0
        self.resolved = 0
        self.transient = 0  # verdicts that ended before they were confirmed
        self.ticks = 0  # ticks spent in confirmed deadlocks, from their verdict's first tick

    def update(
        self, committed: NDArray[np.int64], needed: NDArray[np.int64], moving: NDArray[np.bool_]
    ) -> bool:
        """``committed[r]``: object robot r is committed to, or -1. Returns whether a confirmed
        deadlock is in force after this tick."""
        now = bool(len(committed)) and bool((committed >= 0).all()) and not bool(moving.any())
        if now:
            counts = np.bincount(committed, minlength=self.n_objects)
            objects = np.unique(committed)
            now = bool((counts[objects] < needed[objects]).all())
        if not now:
            self.update_free()
            return False
        self.verdict = True
        self.held += 1
        if self.deadlocked:
            self.ticks += 1
        elif self.held > self.round_trip and not self.channel.in_flight:
            self.deadlocked = True
            self.entered += 1
            self.ticks += self.held
        return self.deadlocked

    def update_free(self) -> None:
        """The verdict for a tick at which it does not hold (e.g. some robot is committed to
        nothing): a confirmed deadlock is resolved, an unconfirmed verdict was transient."""
        if self.deadlocked:
            self.resolved += 1
        elif self.verdict:
            self.transient += 1
        self.deadlocked = False
        self.verdict = False
        self.held = 0

    @property
    def unresolved(self) -> int:
        return int(self.deadlocked)
