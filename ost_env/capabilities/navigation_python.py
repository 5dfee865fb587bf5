"""Motor-schema navigation on Python floats, for small teams.

For a few robots numpy's per-call overhead, not arithmetic, dominates a navigation step, so
:func:`ost_env.capabilities.navigation.navigate` sends teams with N * (N + M) up to
``PYTHON_MAX_PAIRS`` here. The schema is the one documented in
:mod:`ost_env.capabilities.navigation`, term by term and in the same operation order as its numpy
paths; only the order in which a robot's repulsions are summed differs (agreement to ~1e-15).
"""

from __future__ import annotations

import math
from bisect import bisect_left, bisect_right
from itertools import compress

import numpy as np
from numpy.typing import NDArray

from ost_env.world.params import PhysicsParams

__all__ = ["navigate_python"]


def navigate_python(
    pos: NDArray[np.float64],
    goal: NDArray[np.float64],
    act: NDArray[np.bool_],
    p: PhysicsParams,
    object_positions: NDArray[np.float64] | None,
    object_radii: NDArray[np.float64] | None,
    object_mask: NDArray[np.bool_] | None,
    own: NDArray[np.intp] | None,
    swirl: float,
) -> NDArray[np.float64]:
    """The whole schema on Python floats: for a few robots numpy's per-call overhead dominates.

    Same formula, term by term and in the same operation order, as the numpy paths; only the
    order in which a robot's repulsions are summed differs. Candidate pairs come from a strip
    of the obstacles sorted by x (two bisections per robot): for the sizes ``auto`` sends here
    that beats a dict-of-cells grid, whose nine lookups per robot cost more than they save.
    ``own`` is the validated per-robot goal object (-1 for none), or None.
    """
    n = len(pos)
    active = act.tolist()
    if not any(active):
        return np.zeros((n, 2), dtype=np.float64)
    r = p.robot_radius
    cap = p.avoid_range
    speed = p.speed
    slow = 3.0 * p.step_length
    to_speed = speed / slow
    scale = p.avoid_gain * speed
    # Gap to the right (top) wall is (width - r) - x, computed as -x + far_x like the numpy path.
    far_x = p.area_width - r
    far_y = p.area_height - r

    xy = pos.tolist()
    # Discs (x, y, touch distance, id): robots are 0..n-1, object k is n + k.
    rr = r + r
    discs = [(x, y, rr, i) for i, (x, y) in enumerate(xy)]
    biggest = r
    if object_positions is not None and len(object_positions):
        if object_radii is None:
            raise ValueError("object_radii is required with object_positions")
        obj = np.asarray(object_positions, dtype=np.float64).reshape(-1, 2).tolist()
        rad = np.asarray(object_radii, dtype=np.float64).reshape(-1).tolist()
        ids = range(n, n + len(obj))
        objs = [(x, y, t + r, j) for (x, y), t, j in zip(obj, rad, ids, strict=True)]
        if object_mask is None:
            discs += objs
        else:
            discs += compress(objs, np.asarray(object_mask, dtype=bool).reshape(-1).tolist())
        biggest = max(biggest, *rad)
    discs.sort()
    xs = [d[0] for d in discs]
    # A pair pushes only below centre distance avoid_range + touch, at most this.
    lim = cap + r + biggest
    owns = [-1] * n if own is None else own.tolist()

    hypot = math.hypot
    out: list[float] = []
    for i, (x, y), (gx, gy) in zip(range(n), xy, goal.tolist(), strict=True):
        if not active[i]:
            out += (0.0, 0.0)
            continue
        tx = gx - x
        ty = gy - y
        dist = hypot(tx, ty)
        gain = ((dist if dist < slow else slow) / dist if dist > 0 else 0.0) * to_speed
        vx = tx * gain
        vy = ty * gain

        itself = (i, n + owns[i] if owns[i] >= 0 else i)
        px = 0.0
        py = 0.0
        for ox, oy, touch, j in discs[bisect_left(xs, x - lim) : bisect_right(xs, x + lim)]:
            if j in itself:
                continue
            dx = x - ox
            dy = y - oy
            d = hypot(dx, dy)
            gap = d - touch
            # reach <= avoid_range: this skips only pairs that cannot push, before a hypot.
            if gap >= cap or d <= 0:
                continue
            reach = hypot(gx - ox, gy - oy) - touch
            if reach > cap:
                reach = cap
            # max(gap, 0) < reach, the numpy paths' test.
            if reach > 0.0 and gap < reach:
                w = (1.0 - gap / reach) / d
                px += w * dx
                py += w * dy
        px *= scale
        py *= scale
        if swirl:
            vx -= swirl * py
            vy += swirl * px
        vx += px
        vy += py
        vx += _walls_push(x, gx, r, far_x, cap, scale)
        vy += _walls_push(y, gy, r, far_y, cap, scale)

        spd = hypot(vx, vy)
        if spd > speed:
            f = speed / spd
            vx *= f
            vy *= f
        out += (vx, vy)
    return np.array(out, dtype=np.float64).reshape(n, 2)


def _walls_push(c: float, goal: float, r: float, far: float, cap: float, scale: float) -> float:
    """Push along one axis from its two walls: the low one (gap c - r) minus the high one
    (gap far - c). A wall pushes only if its gap is below avoid_range and the goal's gap is
    positive: a cheap pre-test that spares the call for a robot away from the walls."""
    low = high = 0.0
    gap, goal_gap = c - r, goal - r
    if gap < cap and goal_gap > 0.0:
        low = _wall_push(gap, goal_gap, cap, scale)
    gap, goal_gap = -c + far, -goal + far
    if gap < cap and goal_gap > 0.0:
        high = _wall_push(gap, goal_gap, cap, scale)
    return low - high


def _wall_push(gap: float, goal_gap: float, cap: float, scale: float) -> float:
    reach = goal_gap if goal_gap < cap else cap
    # max(gap, 0) < reach, as in the numpy paths' wall repulsion.
    if reach > 0.0 and gap < reach:
        return (1.0 - gap / reach) * scale
    return 0.0
