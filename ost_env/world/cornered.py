"""Free robots that a carried group must not push: those already backed by something else.

A carried group pushes free robots aside (they weigh 1/40 of a holder), counting on them to give
way. A free robot that touches something that cannot give way (a resting object, a robot pinned
to one, a wall) or another carried group cannot: pushed towards it, it is squeezed between two
bodies the solver cannot both satisfy, and the light robot between heavy ones is where the
iterative solver fails. It overlapped the resting object by 6 cm and the pusher's holder was
dragged 0.30 m from its place on the object (N = 7, n_max = 7, seed 57), or the robot was shot
out at 2.3 times its top speed (N = 8, n_max = 8, seed 85). :func:`cornered` finds such robots;
group steering then treats each as an obstacle (:mod:`ost_env.world.steering`), so the group
slides along it or goes round, and never drives into it.

A free robot is *backed* if it lies within :data:`TOUCH` of a still disc (a resting object or a
holder pinned to one) or of a wall, or of a robot backed that way (chains of touching robots),
or of members of two carried groups; it is backed *by group j* if it touches members of group j
only. A backed robot is an obstacle to every group; one backed by group j to every group but j
(j pushes it away from itself freely).
"""

from __future__ import annotations

import math
from bisect import bisect_left, bisect_right
from collections.abc import Sequence

from ost_env.world.steering import CLEARANCE, Disc

__all__ = ["ANY", "TOUCH", "cornered"]

TOUCH = CLEARANCE
"""Gap (m) below which two discs, or a disc and a wall, count as touching."""
ANY = -1
"""Backer of a robot that is an obstacle to every carried group."""


def cornered(
    free: Sequence[tuple[float, float]],
    radius: float,
    still: Sequence[Disc],
    still_xs: Sequence[float],
    moving: Sequence[Disc],
    biggest: float,
    width: float,
    height: float,
) -> list[tuple[float, float, int]]:
    """The backed robots among ``free`` (centres of free robots of ``radius``): x, y, and
    :data:`ANY` or the id of the one carried group that backs it. ``still`` are sorted with
    their x in ``still_xs``, ``moving`` (sorted) are the carried groups' members (object id
    last), all of radius at most ``biggest``; the area is ``width`` x ``height``."""
    hypot = math.hypot
    reach = radius + biggest + TOUCH
    moving_xs = [d[0] for d in moving]
    backer: list[int | None] = []
    for x, y in free:
        b: int | None = None
        if min(x, y, width - x, height - y) - radius < TOUCH:
            b = ANY
        else:
            lo, hi = bisect_left(still_xs, x - reach), bisect_right(still_xs, x + reach)
            for cx, cy, cr, _ in still[lo:hi]:
                if hypot(cx - x, cy - y) - radius - cr < TOUCH:
                    b = ANY
                    break
        if b is None:
            lo, hi = bisect_left(moving_xs, x - reach), bisect_right(moving_xs, x + reach)
            for cx, cy, cr, j in moving[lo:hi]:
                if hypot(cx - x, cy - y) - radius - cr < TOUCH:
                    if b is None:
                        b = j
                    elif b != j:
                        b = ANY
                        break
        backer.append(b)
    # Chains: a robot touching one backed by anything fixed is backed so too (a search outwards
    # from those, over the robots sorted by x).
    touch2 = 2 * radius + TOUCH
    order = sorted(range(len(free)), key=lambda i: free[i])
    xs = [free[i][0] for i in order]
    todo = [i for i in order if backer[i] == ANY]
    while todo:
        x, y = free[todo.pop()]
        for k in order[bisect_left(xs, x - touch2) : bisect_right(xs, x + touch2)]:
            if backer[k] != ANY and hypot(free[k][0] - x, free[k][1] - y) < touch2:
                backer[k] = ANY
                todo.append(k)
    return [(x, y, b) for (x, y), b in zip(free, backer, strict=True) if b is not None]
