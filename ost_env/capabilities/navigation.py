"""Reactive navigation: a motor schema (Arkin's) that turns goals into desired velocities.

Each active robot sums three vectors:

- **move-to-goal**: toward its goal at top speed, slowing linearly within three step lengths so
  that it stops on the goal instead of oscillating around it;
- **avoid-obstacle**: away from every other robot, every non-delivered object other than its own
  goal object, and every wall whose surface gap is below ``avoid_range``, growing linearly from 0
  at ``avoid_range`` to ``avoid_gain * speed`` at contact;
- **swirl**: the robot/object part of that repulsion rotated by +90 degrees and scaled, so two
  robots meeting head-on (or a robot facing an obstacle square on) sidestep in opposite senses
  instead of deadlocking. It is deterministic: no noise is needed to break the symmetry.

An obstacle never repels a robot from a place closer to it than the robot's own goal is: the
range of each repulsion is capped by the goal's gap to that obstacle. Without that cap a goal
within ``avoid_range`` of a wall, an object or a waiting robot is an unreachable equilibrium.
The sum is clipped to top speed; inactive robots get zero.

One compiled kernel (:mod:`ost_env.capabilities.jit`) computes it for any team size: the disc
obstacles are sorted by x once per call and each robot visits only the strip of them within
reach along x (two binary searches), so a tick costs O((N + M) log(N + M)) plus the pairs in
reach, never all pairs.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from ost_env.capabilities.jit import kernel, scalars
from ost_env.capabilities.sensing import object_arrays
from ost_env.world.params import PhysicsParams

__all__ = ["SWIRL", "approach_point", "navigate"]

SWIRL = 0.5
"""Default tangential share of the robot/object repulsion."""

_NO_OBJECTS = np.zeros((0, 2), dtype=np.float64)


def navigate(
    positions: NDArray[np.float64],
    goals: NDArray[np.float64],
    active: NDArray[np.bool_],
    params: PhysicsParams,
    *,
    object_positions: NDArray[np.float64] | None = None,
    object_radii: NDArray[np.float64] | None = None,
    object_mask: NDArray[np.bool_] | None = None,
    goal_objects: NDArray[np.intp] | None = None,
    swirl: float = SWIRL,
) -> NDArray[np.float64]:
    """Desired velocities (N, 2) that take each active robot to its goal around obstacles.

    ``object_mask`` marks the objects that are obstacles (e.g. not delivered); ``goal_objects[i]``
    is the object robot i is approaching (never repelled by it) or -1. All robots repel active
    ones, whether active themselves or not. Coincident centres push nothing (the solver
    separates them).
    """
    pos = np.ascontiguousarray(positions, dtype=np.float64).reshape(-1, 2)
    goal = np.ascontiguousarray(goals, dtype=np.float64).reshape(-1, 2)
    act = np.ascontiguousarray(active, dtype=np.bool_).reshape(-1)
    n = len(pos)
    if goal.shape != pos.shape or act.shape != (n,):
        raise ValueError(
            f"positions {pos.shape}, goals {goal.shape} and active {act.shape} must agree"
        )
    if object_positions is None:
        obj, rad, keep = _NO_OBJECTS, np.zeros(0), np.zeros(0, dtype=np.bool_)
    elif object_radii is None:
        raise ValueError("object_radii is required with object_positions")
    else:
        obj, rad, keep = object_arrays(object_positions, object_radii, object_mask, "object_mask")
    if goal_objects is None:
        own = np.full(n, -1, dtype=np.int64)  # no goal objects
    else:
        own = np.ascontiguousarray(goal_objects, dtype=np.int64).reshape(-1)
        if own.shape != (n,):
            raise ValueError(f"goal_objects must have shape ({n},), got {own.shape}")
    p, turn = params, float(swirl)
    consts = scalars(p, ("navigation", turn), lambda: (
        p.robot_radius, p.avoid_range, p.speed, 3.0 * p.step_length, p.avoid_gain, turn,
        p.area_width, p.area_height,
    ))  # fmt: skip
    return _schema(pos, goal, act, obj, rad, keep, own, consts)


def approach_point(
    robot_pos: NDArray[np.float64] | tuple[float, float],
    obj_pos: NDArray[np.float64] | tuple[float, float],
    obj_radius: float,
    robot_radius: float,
    slot: int,
    n_slots: int,
    *,
    gap: float = 0.05,
    base_angle: float = 0.0,
) -> tuple[float, float]:
    """Goal from which a robot can grasp the object: a point ``gap`` off the object's rim.

    With one slot it is the rim point facing the robot. With ``n_slots`` helpers, slot k sits at
    angle ``base_angle + 2 pi k / n_slots`` around the object, so helpers that agree on their slot
    numbers stand at distinct, evenly spread places. Keep ``gap`` below the grasp margin.
    """
    if isinstance(n_slots, bool) or n_slots < 1 or not 0 <= slot < n_slots:
        raise ValueError(f"need n_slots >= 1 and 0 <= slot < n_slots, got {slot!r}, {n_slots!r}")
    ox, oy = float(obj_pos[0]), float(obj_pos[1])
    ring = float(obj_radius) + float(robot_radius) + float(gap)
    if n_slots == 1:
        dx, dy = float(robot_pos[0]) - ox, float(robot_pos[1]) - oy
        angle = math.atan2(dy, dx) if (dx or dy) else base_angle
    else:
        angle = base_angle + 2.0 * math.pi * slot / n_slots
    return ox + ring * math.cos(angle), oy + ring * math.sin(angle)


@kernel
def _schema(
    pos: NDArray[np.float64],
    goal: NDArray[np.float64],
    act: NDArray[np.bool_],
    obj: NDArray[np.float64],
    rad: NDArray[np.float64],
    keep: NDArray[np.bool_],
    own: NDArray[np.int64],
    consts: NDArray[np.float64],
) -> NDArray[np.float64]:
    """The schema for every robot (zeros for inactive ones). ``consts``: robot
    radius, avoid range, top speed, slow-down distance, avoid gain, swirl, area width, height
    (one array: numba's dispatch costs per argument)."""
    r, cap, speed, slow, gain_avoid, swirl, width, height = (
        consts[0], consts[1], consts[2], consts[3], consts[4], consts[5], consts[6], consts[7]
    )  # fmt: skip
    n = pos.shape[0]
    m = obj.shape[0]
    out = np.zeros((n, 2))
    # Discs: robots 0..n-1 (touch distance 2r), then the kept objects as n + k (touch r_k + r).
    size = n
    for k in range(m):
        if keep[k]:
            size += 1
    dx_ = np.empty(size)
    dy_ = np.empty(size)
    touch_ = np.empty(size)
    id_ = np.empty(size, dtype=np.int64)
    biggest = r
    for i in range(n):
        dx_[i] = pos[i, 0]
        dy_[i] = pos[i, 1]
        touch_[i] = r + r
        id_[i] = i
    c = n
    for k in range(m):
        if keep[k]:
            dx_[c] = obj[k, 0]
            dy_[c] = obj[k, 1]
            touch_[c] = rad[k] + r
            id_[c] = n + k
            if rad[k] > biggest:
                biggest = rad[k]
            c += 1
    order = np.argsort(dx_, kind="mergesort")
    xs = dx_[order]
    ys = dy_[order]
    touch = touch_[order]
    ids = id_[order]
    # A pair pushes only below centre distance avoid_range + touch, at most this.
    lim = cap + r + biggest
    to_speed = speed / slow
    scale = gain_avoid * speed
    far_x = width - r
    far_y = height - r
    for i in range(n):
        if not act[i]:
            continue
        x = pos[i, 0]
        y = pos[i, 1]
        gx = goal[i, 0]
        gy = goal[i, 1]
        tx = gx - x
        ty = gy - y
        dist = math.hypot(tx, ty)
        gain = 0.0
        if dist > 0.0:
            gain = (dist if dist < slow else slow) / dist * to_speed
        vx = tx * gain
        vy = ty * gain
        mine = n + own[i] if own[i] >= 0 else i
        px = 0.0
        py = 0.0
        lo = np.searchsorted(xs, x - lim, side="left")
        hi = np.searchsorted(xs, x + lim, side="right")
        for s in range(lo, hi):
            j = ids[s]
            if j in (i, mine):
                continue
            ox = xs[s]
            oy = ys[s]
            ddx = x - ox
            ddy = y - oy
            d = math.hypot(ddx, ddy)
            gap = d - touch[s]
            if gap >= cap or d <= 0.0:
                continue
            reach = math.hypot(gx - ox, gy - oy) - touch[s]
            if reach > cap:
                reach = cap
            # max(gap, 0) < reach: the repulsion's reach is the goal's own gap, capped.
            if reach > 0.0 and gap < reach:
                w = (1.0 - gap / reach) / d
                px += w * ddx
                py += w * ddy
        px *= scale
        py *= scale
        vx -= swirl * py
        vy += swirl * px
        vx += px
        vy += py
        vx += _walls(x, gx, r, far_x, cap, scale)
        vy += _walls(y, gy, r, far_y, cap, scale)
        spd = math.hypot(vx, vy)
        if spd > speed:
            f = speed / spd
            vx *= f
            vy *= f
        out[i, 0] = vx
        out[i, 1] = vy
    return out


@kernel
def _walls(c: float, goal: float, r: float, far: float, cap: float, scale: float) -> float:
    """Push along one axis from its two walls: the low one (gap c - r) minus the high one
    (gap far - c), each only if the goal's own gap to that wall is positive."""
    return _wall(c - r, goal - r, cap, scale) - _wall(far - c, far - goal, cap, scale)


@kernel
def _wall(gap: float, goal_gap: float, cap: float, scale: float) -> float:
    reach = goal_gap if goal_gap < cap else cap
    if reach > 0.0 and gap < reach:
        return (1.0 - gap / reach) * scale
    return 0.0
