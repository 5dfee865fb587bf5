"""How a learned module's decisions become a robot's action, its mask and its observation.

One flat ``Discrete`` holds every discrete decision a robot can face, in blocks:

| actions | meaning |
|---|---|
| 0 | no-op: the only action open when the robot has no discrete decision pending |
| 1 .. C | cooperation (C = max(K + 1, 2^K), K = ``decision_options``), by the pending kind: |
| | offer-help: 1 + k answers option k, 1 + K declines (no reply; the request stays |
| | deferred) |
| | select-partner: 1 + b accepts the options whose bits are set in b (at most |
| | ``needed``; b = 0 accepts none and keeps waiting); the other repliers are rejected |
| | resolution: 1 + k helps blocked robot k (itself: "I am the one to be helped") |
| C+1 .. C+G | search: 1 + C + g sends the robot to cell g of its own subarea (uncovered |
| | cells only) |

Blocks of modules that are not learned are absent. Motion's decision is a velocity: a
``Box(-1, 1, (2,), float64)`` scaled by the top speed. With motion alone the action space is that
Box; with motion and a discrete module it is ``Dict(decision=Discrete, velocity=Box)``.
"""

from __future__ import annotations

from collections.abc import Collection
from typing import Any

import numpy as np
from gymnasium import spaces
from numpy.typing import NDArray

from protocols.decisions import BlockedPeer, DecisionPoint, HelpRequest, Place, Reply

COOPERATION_KINDS = ("offer-help", "select-partner", "resolution")
SEARCH_KIND = "next-cell"
MOTION_KIND = "velocity"
KINDS = (*COOPERATION_KINDS, SEARCH_KIND, MOTION_KIND)
"""Every kind of decision point, in the order of the observation's ``decision`` one-hot."""

OPTION_FEATURES = 8
"""Per option: present, object dx, dy (/ area), n_i / n_max, other robot dx, dy (/ area),
age (ticks since its message / wait timeout, capped at 1), is the deciding robot itself."""


class ActionLayout:
    """The action space, masks and decoding for one configuration's learned modules."""

    def __init__(self, learned: Collection[str], k: int, cells: int) -> None:
        self.k = k
        self.cooperation = "cooperation" in learned
        self.search = "search" in learned
        self.motion = "motion" in learned
        self.coop_start = 1
        self.coop_size = max(k + 1, 2**k) if self.cooperation else 0
        self.search_start = 1 + self.coop_size
        self.search_size = cells if self.search else 0
        self.n = 1 + self.coop_size + self.search_size
        self.discrete = self.cooperation or self.search
        self._velocity = spaces.Box(-1.0, 1.0, (2,), np.float64)
        self._choices = spaces.Discrete(self.n)

    def space(self) -> spaces.Space[Any]:
        if self.motion and self.discrete:
            return spaces.Dict({"decision": self._choices, "velocity": self._velocity})
        return self._velocity if self.motion else self._choices

    # -- masks -----------------------------------------------------------------------------
    def mask(self, point: DecisionPoint | None) -> NDArray[np.int8]:
        """The discrete actions open for a robot whose pending point is ``point``."""
        out = np.zeros(self.n, dtype=np.int8)
        if point is None or point.kind == MOTION_KIND:
            out[0] = 1
        elif point.kind == SEARCH_KIND:
            for cell in point.options:
                out[self.search_start + cell.index] = 1  # type: ignore[union-attr]
        else:
            for action in self._coop_actions(point):
                out[action] = 1
        return out

    def _coop_actions(self, point: DecisionPoint) -> list[int]:
        shown = min(self.k, len(point.options))
        base = self.coop_start
        if point.kind == "offer-help":
            return [base + i for i in range(shown)] + [base + self.k]
        if point.kind == "select-partner":
            return [base + bits for bits in range(2**shown) if bits.bit_count() <= point.needed]
        return [base + i for i in range(shown)]

    # -- choices ---------------------------------------------------------------------------
    def decode(self, point: DecisionPoint, action: int) -> object:
        """The choice a (masked-valid) discrete action means for ``point``."""
        if point.kind == SEARCH_KIND:
            return action - self.search_start
        a = action - self.coop_start
        if point.kind == "offer-help":
            return None if a == self.k else a
        if point.kind == "select-partner":
            return tuple(i for i in range(self.k) if a >> i & 1)
        return a

    def encode(self, point: DecisionPoint, choice: object) -> int:
        """The discrete action for ``choice`` (the inverse of :meth:`decode`); ValueError if
        the choice picks an option beyond the K shown."""
        if point.kind == SEARCH_KIND:
            return self.search_start + int(choice)  # type: ignore[call-overload]
        if point.kind == "offer-help" and choice is None:
            return self.coop_start + self.k
        picks = choice if isinstance(choice, tuple) else (choice,)
        if any(not isinstance(i, int) or i >= self.k for i in picks):
            raise ValueError(
                f"{point.kind} choice {choice!r} picks an option beyond the "
                f"{self.k} shown (decision_options)"
            )
        if point.kind == "select-partner":
            return self.coop_start + sum(1 << i for i in picks)
        return self.coop_start + int(choice)  # type: ignore[call-overload]


def option_rows(
    point: DecisionPoint | None,
    k: int,
    here: tuple[float, float],
    size: tuple[float, float],
    n_max: int,
    wait_ticks: int,
    tick: int,
) -> list[float]:
    """The ``options`` observation field: K rows of :data:`OPTION_FEATURES` floats."""
    out = [0.0] * (k * OPTION_FEATURES)
    if point is None or point.kind not in COOPERATION_KINDS:
        return out  # a search decision's options are the coverage field
    x, y = here
    w, h = size
    for i, option in enumerate(point.options[:k]):
        if isinstance(option, Place):
            continue
        row = i * OPTION_FEATURES
        ox, oy = option.location
        out[row] = 1.0
        out[row + 1], out[row + 2] = (ox - x) / w, (oy - y) / h
        out[row + 3] = option.n_required / n_max
        if isinstance(option, HelpRequest | Reply):
            px, py = (
                option.requester_position
                if isinstance(option, HelpRequest)
                else option.helper_position
            )
            out[row + 4], out[row + 5] = (px - x) / w, (py - y) / h
            out[row + 6] = min(1.0, (tick - option.sent_tick) / wait_ticks)
        elif isinstance(option, BlockedPeer):
            out[row + 7] = 1.0 if option.is_self else 0.0
    return out
