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
The sum is clipped to top speed; inactive robots get zero. Everything is vectorised, and the
neighbour search uses :mod:`ost_env.capabilities.sensing`, O(N) for large teams.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from ost_env.capabilities.sensing import Method, SpatialHash, _use_dense, pairs_within
from ost_env.world.params import PhysicsParams

__all__ = ["SWIRL", "approach_point", "navigate"]

SWIRL = 0.5
"""Default tangential share of the robot/object repulsion."""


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
    method: Method = "auto",
) -> NDArray[np.float64]:
    """Desired velocities (N, 2) that take each active robot to its goal around obstacles.

    ``object_mask`` marks the objects that are obstacles (e.g. not delivered); ``goal_objects[i]``
    is the object robot i is approaching (never repelled by it) or -1. All robots repel active
    ones, whether active themselves or not.
    """
    pos = np.asarray(positions, dtype=np.float64).reshape(-1, 2)
    goal = np.asarray(goals, dtype=np.float64).reshape(-1, 2)
    act = np.asarray(active, dtype=bool).reshape(-1)
    n = len(pos)
    if goal.shape != pos.shape or act.shape != (n,):
        raise ValueError(
            f"positions {pos.shape}, goals {goal.shape} and active {act.shape} must agree"
        )
    p = params
    out = np.zeros((n, 2), dtype=np.float64)
    if not act.any():
        return out

    to_goal = goal - pos
    dist = np.hypot(to_goal[:, 0], to_goal[:, 1])
    slow = 3.0 * p.step_length
    # speed * min(1, dist / slow) along the unit vector to the goal; zero on the goal.
    gain = np.zeros(n)
    np.divide(p.speed * np.minimum(dist, slow) / slow, dist, out=gain, where=dist > 0)
    out += to_goal * gain[:, None]

    push = _robot_repulsion(pos, goal, p, method)
    if object_positions is not None and len(object_positions):
        push += _object_repulsion(
            pos, goal, p, object_positions, object_radii, object_mask, goal_objects, method
        )
    if swirl:
        out[:, 0] -= swirl * push[:, 1]
        out[:, 1] += swirl * push[:, 0]
    out += push
    out += _wall_repulsion(pos, goal, p)

    spd = np.hypot(out[:, 0], out[:, 1])
    fast = spd > p.speed
    out[fast] *= (p.speed / spd[fast])[:, None]
    out[~act] = 0.0
    return out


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


def _falloff(gap: NDArray[np.float64], reach: NDArray[np.float64], p: PhysicsParams) -> NDArray:
    """Repulsion magnitude: avoid_gain * speed * (1 - gap / reach) inside reach, else 0."""
    out = np.zeros_like(gap)
    np.divide(gap, reach, out=out, where=reach > 0)
    np.subtract(1.0, out, out=out)
    out[(gap >= reach) | (reach <= 0)] = 0.0
    out *= p.avoid_gain * p.speed
    return out


def _robot_repulsion(
    pos: NDArray[np.float64], goal: NDArray[np.float64], p: PhysicsParams, method: Method
) -> NDArray[np.float64]:
    n = len(pos)
    push = np.zeros((n, 2), dtype=np.float64)
    diam = 2.0 * p.robot_radius
    i, j = pairs_within(pos, p.avoid_range + diam, method=method)
    if not len(i):
        return push
    d = pos[i] - pos[j]
    dist = np.hypot(d[:, 0], d[:, 1])
    gap = dist - diam
    # Unit vector from j to i; coincident robots push along +x so the force is never NaN.
    u = np.zeros_like(d)
    u[:, 0] = 1.0
    np.divide(d, dist[:, None], out=u, where=dist[:, None] > 0)
    for me, other, sign in ((i, j, 1.0), (j, i, -1.0)):
        g = goal[me] - pos[other]
        reach = np.minimum(p.avoid_range, np.hypot(g[:, 0], g[:, 1]) - diam)
        f = _falloff(gap, reach, p) * sign
        push[:, 0] += np.bincount(me, weights=f * u[:, 0], minlength=n)
        push[:, 1] += np.bincount(me, weights=f * u[:, 1], minlength=n)
    return push


def _object_repulsion(
    pos: NDArray[np.float64],
    goal: NDArray[np.float64],
    p: PhysicsParams,
    object_positions: NDArray[np.float64],
    object_radii: NDArray[np.float64] | None,
    object_mask: NDArray[np.bool_] | None,
    goal_objects: NDArray[np.intp] | None,
    method: Method,
) -> NDArray[np.float64]:
    n = len(pos)
    push = np.zeros((n, 2), dtype=np.float64)
    obj = np.asarray(object_positions, dtype=np.float64).reshape(-1, 2)
    if object_radii is None:
        raise ValueError("object_radii is required with object_positions")
    rad = np.asarray(object_radii, dtype=np.float64).reshape(-1)
    ids = np.arange(len(obj)) if object_mask is None else np.flatnonzero(object_mask)
    if not len(ids):
        return push
    cutoff = p.avoid_range + p.robot_radius + float(rad[ids].max())
    dense = _use_dense(method, n, len(ids))
    if dense:
        ri, kk = np.nonzero(np.ones((n, len(ids)), dtype=bool))
    else:
        grid = SpatialHash(cutoff)
        grid.build(obj[ids])
        ri, kk = grid.candidates(pos)
    k = ids[kk]
    d = pos[ri] - obj[k]
    dist = np.hypot(d[:, 0], d[:, 1])
    keep = dist < cutoff
    if goal_objects is not None:
        keep &= np.asarray(goal_objects).reshape(-1)[ri] != k
    ri, k, d, dist = ri[keep], k[keep], d[keep], dist[keep]
    if not dense:
        # bincount sums in pair order: put the hash's pairs in the dense path's (robot, object)
        # order so both paths give bit-identical velocities.
        order = np.argsort(ri.astype(np.int64) * len(obj) + k, kind="stable")
        ri, k, d, dist = ri[order], k[order], d[order], dist[order]
    gap = dist - p.robot_radius - rad[k]
    g = goal[ri] - obj[k]
    reach = np.minimum(p.avoid_range, np.hypot(g[:, 0], g[:, 1]) - p.robot_radius - rad[k])
    f = _falloff(gap, reach, p)
    u = np.zeros_like(d)
    u[:, 0] = 1.0
    np.divide(d, dist[:, None], out=u, where=dist[:, None] > 0)
    push[:, 0] = np.bincount(ri, weights=f * u[:, 0], minlength=n)
    push[:, 1] = np.bincount(ri, weights=f * u[:, 1], minlength=n)
    return push


def _wall_repulsion(
    pos: NDArray[np.float64], goal: NDArray[np.float64], p: PhysicsParams
) -> NDArray[np.float64]:
    r = p.robot_radius
    # Gaps to the left, bottom, right and top walls, of the robot and of its goal.
    gaps = np.stack((pos[:, 0] - r, pos[:, 1] - r, p.area_width - r - pos[:, 0],
                     p.area_height - r - pos[:, 1]), axis=1)  # fmt: skip
    goal_gaps = np.stack((goal[:, 0] - r, goal[:, 1] - r, p.area_width - r - goal[:, 0],
                          p.area_height - r - goal[:, 1]), axis=1)  # fmt: skip
    f = _falloff(gaps, np.minimum(p.avoid_range, goal_gaps), p)
    return np.stack((f[:, 0] - f[:, 2], f[:, 1] - f[:, 3]), axis=1)
