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
The sum is clipped to top speed; inactive robots get zero. The numpy paths here are vectorised,
and their neighbour search uses :mod:`ost_env.capabilities.sensing`, O(N) for large teams; small
teams take the pure-Python path of :mod:`ost_env.capabilities.navigation_python`.
"""

from __future__ import annotations

import math
from typing import Literal

import numpy as np
from numpy.typing import NDArray

from ost_env.capabilities.navigation_python import navigate_python
from ost_env.capabilities.sensing import DENSE_MAX_PAIRS, SpatialHash
from ost_env.world.params import PhysicsParams

__all__ = ["PYTHON_MAX_PAIRS", "SWIRL", "NavMethod", "approach_point", "navigate"]

NavMethod = Literal["auto", "dense", "hash", "python"]

PYTHON_MAX_PAIRS = 8192
"""``auto`` uses the pure-Python path while N * (N + M) is at most this.

Measured with M = 2N at the default density: python beats both numpy paths up to N ~ 50 (336 vs
422 us at N = 48) and ties the hash path at N = 64; its cost grows with N times the x-strip, so
beyond that the hash path wins. Above this bound ``auto`` falls back to the dense/hash rule.
"""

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
    method: NavMethod = "auto",
) -> NDArray[np.float64]:
    """Desired velocities (N, 2) that take each active robot to its goal around obstacles.

    ``object_mask`` marks the objects that are obstacles (e.g. not delivered); ``goal_objects[i]``
    is the object robot i is approaching (never repelled by it) or -1. All robots repel active
    ones, whether active themselves or not. The dense, hash and python paths agree to rounding
    (~1e-15); ``auto`` picks by size (N and M) only, so a given scene always takes the same path.
    """
    pos = np.asarray(positions, dtype=np.float64).reshape(-1, 2)
    goal = np.asarray(goals, dtype=np.float64).reshape(-1, 2)
    act = np.asarray(active, dtype=bool).reshape(-1)
    n = len(pos)
    if goal.shape != pos.shape or act.shape != (n,):
        raise ValueError(
            f"positions {pos.shape}, goals {goal.shape} and active {act.shape} must agree"
        )
    m = 0 if object_positions is None else len(object_positions)
    path = _pick(method, n, n + m)
    p = params
    if path == "python":
        own = _own(goal_objects, n)
        return navigate_python(
            pos, goal, act, p, object_positions, object_radii, object_mask, own, swirl
        )
    if not act.any():
        return np.zeros((n, 2), dtype=np.float64)

    to_goal = goal - pos
    dist = np.hypot(to_goal[:, 0], to_goal[:, 1])
    slow = 3.0 * p.step_length
    # speed * min(1, dist / slow) along the unit vector to the goal; zero on the goal.
    gain = np.zeros(n)
    np.divide(np.minimum(dist, slow), dist, out=gain, where=dist > 0)
    out = to_goal * (gain * (p.speed / slow))[:, None]

    centres, radii, skip = _discs(pos, p, object_positions, object_radii, object_mask)
    own = _own(goal_objects, n)
    if path == "dense":
        push = _disc_push_dense(pos, goal, centres, radii, skip, own, p)
    else:
        push = _disc_push_hash(pos, goal, centres, radii, skip, own, p)
    if swirl:
        out[:, 0] -= swirl * push[:, 1]
        out[:, 1] += swirl * push[:, 0]
    out += push
    out += _wall_repulsion(pos, goal, p)

    spd = np.hypot(out[:, 0], out[:, 1])
    fast = spd > p.speed
    if fast.any():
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


def _pick(method: NavMethod, n_queries: int, n_discs: int) -> NavMethod:
    """The path that computes the push; ``auto`` depends on the sizes only (determinism)."""
    if method in ("dense", "hash", "python"):
        return method
    if method != "auto":
        raise ValueError(f"method must be 'auto', 'dense', 'hash' or 'python', got {method!r}")
    pairs = n_queries * n_discs
    if pairs <= PYTHON_MAX_PAIRS:
        return "python"
    return "dense" if pairs <= DENSE_MAX_PAIRS else "hash"


def _own(goal_objects: NDArray[np.intp] | None, n: int) -> NDArray[np.intp] | None:
    if goal_objects is None:
        return None
    own = np.asarray(goal_objects, dtype=np.intp).reshape(-1)
    if own.shape != (n,):
        raise ValueError(f"goal_objects must have shape ({n},), got {own.shape}")
    return own


def _discs(
    pos: NDArray[np.float64],
    p: PhysicsParams,
    object_positions: NDArray[np.float64] | None,
    object_radii: NDArray[np.float64] | None,
    object_mask: NDArray[np.bool_] | None,
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.intp]]:
    """Every disc obstacle: the N robots first, then the M objects.

    Returns centres (N + M, 2), radii and ``skip``, the object ids (offset by N) that are no
    obstacle; robots and objects obey one repulsion formula.
    """
    n = len(pos)
    if object_positions is None or not len(object_positions):
        return pos, np.full(n, p.robot_radius), np.zeros(0, dtype=np.intp)
    if object_radii is None:
        raise ValueError("object_radii is required with object_positions")
    obj = np.asarray(object_positions, dtype=np.float64).reshape(-1, 2)
    rad = np.asarray(object_radii, dtype=np.float64).reshape(-1)
    centres = np.concatenate((pos, obj))
    radii = np.concatenate((np.full(n, p.robot_radius), rad))
    skip = np.zeros(0, dtype=np.intp)
    if object_mask is not None:
        skip = n + np.flatnonzero(~np.asarray(object_mask, dtype=bool))
    return centres, radii, skip


def _falloff_terms(
    dx: NDArray[np.float64],
    dy: NDArray[np.float64],
    gap: NDArray[np.float64],
    reach: NDArray[np.float64],
    dist: NDArray[np.float64],
) -> NDArray[np.float64]:
    """Per-pair weight w with push = w * (dx, dy): (1 - gap / reach) / dist inside reach, else 0.

    Coincident centres (dist 0) push nothing: the solver separates them.
    """
    on = np.maximum(gap, 0.0) < reach  # also false wherever reach <= 0
    w = np.zeros_like(gap)
    np.divide(gap, reach, out=w, where=on)
    np.subtract(1.0, w, out=w, where=on)
    np.divide(w, dist, out=w, where=on & (dist > 0))
    w[on & (dist <= 0)] = 0.0
    return w


def _gaps(
    dx: NDArray[np.float64],
    dy: NDArray[np.float64],
    gdx: NDArray[np.float64],
    gdy: NDArray[np.float64],
    touch: NDArray[np.float64],
    p: PhysicsParams,
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """Per robot-disc pair: centre distance, surface gap, and the repulsion's reach (the goal's
    gap to the disc, capped at avoid_range), from the robot's and its goal's offsets."""
    dist = np.hypot(dx, dy)
    gap = dist - touch
    reach = np.hypot(gdx, gdy)
    reach -= touch
    np.minimum(reach, p.avoid_range, out=reach)
    return dist, gap, reach


def _disc_push_dense(
    pos: NDArray[np.float64],
    goal: NDArray[np.float64],
    centres: NDArray[np.float64],
    radii: NDArray[np.float64],
    skip: NDArray[np.intp],
    own: NDArray[np.intp] | None,
    p: PhysicsParams,
) -> NDArray[np.float64]:
    n = len(pos)
    dx = pos[:, 0, None] - centres[None, :, 0]
    dy = pos[:, 1, None] - centres[None, :, 1]
    gdx = goal[:, 0, None] - centres[None, :, 0]
    gdy = goal[:, 1, None] - centres[None, :, 1]
    dist, gap, reach = _gaps(dx, dy, gdx, gdy, radii + p.robot_radius, p)
    # A zero reach switches a pair off: a robot and itself, non-obstacles, its own goal object.
    np.fill_diagonal(reach[:, :n], 0.0)
    if len(skip):
        reach[:, skip] = 0.0
    if own is not None:
        rows = np.flatnonzero(own >= 0)
        reach[rows, n + own[rows]] = 0.0
    w = _falloff_terms(dx, dy, gap, reach, dist)
    scale = p.avoid_gain * p.speed
    return np.stack(((w * dx).sum(axis=1), (w * dy).sum(axis=1)), axis=1) * scale


def _disc_push_hash(
    pos: NDArray[np.float64],
    goal: NDArray[np.float64],
    centres: NDArray[np.float64],
    radii: NDArray[np.float64],
    skip: NDArray[np.intp],
    own: NDArray[np.intp] | None,
    p: PhysicsParams,
) -> NDArray[np.float64]:
    n = len(pos)
    grid = SpatialHash(p.avoid_range + p.robot_radius + float(radii.max()))
    grid.build(centres)
    i, k = grid.candidates(pos)
    keep = i != k
    if len(skip):
        keep &= ~np.isin(k, skip)
    if own is not None:
        # -1 (no goal object) must map to no disc, not to disc n - 1, the last robot.
        own_disc = np.where(own >= 0, n + own, -1)
        keep &= k != own_disc[i]
    i, k = i[keep], k[keep]
    dx = pos[i, 0] - centres[k, 0]
    dy = pos[i, 1] - centres[k, 1]
    gdx = goal[i, 0] - centres[k, 0]
    gdy = goal[i, 1] - centres[k, 1]
    dist, gap, reach = _gaps(dx, dy, gdx, gdy, radii[k] + p.robot_radius, p)
    w = _falloff_terms(dx, dy, gap, reach, dist)
    scale = p.avoid_gain * p.speed
    push = np.empty((n, 2), dtype=np.float64)
    push[:, 0] = np.bincount(i, weights=w * dx, minlength=n)
    push[:, 1] = np.bincount(i, weights=w * dy, minlength=n)
    return push * scale


def _wall_repulsion(
    pos: NDArray[np.float64], goal: NDArray[np.float64], p: PhysicsParams
) -> NDArray[np.float64]:
    r = p.robot_radius
    # Gaps to the left, bottom, right and top walls, of the robot and of its goal.
    far = np.array([-r, -r, p.area_width - r, p.area_height - r])
    sign = np.array([1.0, 1.0, -1.0, -1.0])
    gaps = np.concatenate((pos, pos), axis=1) * sign + far
    reach = np.concatenate((goal, goal), axis=1) * sign + far
    np.minimum(reach, p.avoid_range, out=reach)
    on = np.maximum(gaps, 0.0) < reach
    f = np.zeros_like(gaps)
    np.divide(gaps, reach, out=f, where=on)
    np.subtract(1.0, f, out=f, where=on)
    f *= p.avoid_gain * p.speed
    return f[:, :2] - f[:, 2:]
