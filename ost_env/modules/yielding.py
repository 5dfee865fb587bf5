"""Free robots make way for carried groups: a goal in a group's path moves beside it.

Navigation never repels a robot from a place closer to an obstacle than its own goal is (so that
goals near walls and objects stay reachable). For a carried group that rule is wrong: the group
moves, so a free robot whose goal (home, resume point, sweep target) lies in the group's way
stands its ground there, the group's contact pushes it aside into whatever is beside it, and a
robot caught between a group and a wall stops the group for good (the steering treats free
robots as no obstacle, since they normally get out of the way).

So, before navigation, every free robot (holding nothing) whose goal lies in the path of a carried
group gets a goal beside that path instead. That includes a robot bound for a place at an object (a
requester at its own object, a helper approaching one): standing its ground there, it holds the
group in a rocking standstill (N = 6, n_max = 6, seed 7: a group of five rocked 14 cm back and
forth against a waiting requester for 9,000 ticks). The path is the band of half-width ``extent +
robot_radius + YIELD_CLEARANCE`` along the group's heading (taken from its holders' velocity), from
the group's rear (``extent`` behind its centre) to :data:`YIELD_AHEAD` ahead of its front. The new
goal is the nearest point on the band's edge, on the goal's side of the centre line, or on the
other side where that lies outside the area. Once the group has passed, the goal is the robot's own
again. Deterministic: a function of positions, velocities and indices only, computed by one
compiled kernel (:mod:`ost_env.capabilities.jit`).
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from ost_env.capabilities.jit import kernel, scalars
from ost_env.world.physics import CARRIED, World

__all__ = ["YIELD_AHEAD", "YIELD_CLEARANCE", "make_way"]

YIELD_AHEAD = 3.0
"""Metres ahead of a group's front within which a goal counts as in its way: 6 s of carrying at
the default 0.5 m/s, in which a free robot covers 6 m, more than enough to step aside."""

YIELD_CLEARANCE = 0.15
"""Gap (m) a yielding robot's goal keeps from the edge of the group's swept band."""

_STILL = 1e-6  # m/s: a group slower than this has no heading and sweeps no path


def make_way(
    world: World,
    goals: NDArray[np.float64],
    active: NDArray[np.bool_],
    goal_objects: NDArray[np.intp],
) -> NDArray[np.float64]:
    """The goals to navigate by: ``goals`` itself when no carried group is under way, else a copy
    in which the goals of free active robots (holding nothing) that lie in a carried group's
    path are moved to the edge of that path (see the module docstring). ``goal_objects`` is
    accepted for the caller's symmetry with navigation and not used."""
    p = world.params
    consts = scalars(p, "yielding", lambda: (
        p.robot_radius, p.area_width, p.area_height, YIELD_CLEARANCE, YIELD_AHEAD, _STILL,
    ))  # fmt: skip
    out = _make_way(
        world.robot_positions,
        world.robot_velocities,
        world.robot_holding,
        world.object_status,
        world.object_positions,
        world.object_radii,
        np.ascontiguousarray(active, dtype=np.bool_),
        consts,
        np.ascontiguousarray(goals, dtype=np.float64),
    )
    return goals if out is None else out


@kernel
def _make_way(
    rob: NDArray[np.float64],
    vel: NDArray[np.float64],
    held: NDArray[np.int64],
    status: NDArray[np.int8],
    obj: NDArray[np.float64],
    radii: NDArray[np.float64],
    active: NDArray[np.bool_],
    consts: NDArray[np.float64],
    goals: NDArray[np.float64],
) -> NDArray[np.float64] | None:
    """A copy of ``goals`` with the goals in a group's path moved, or None when no carried
    group is under way."""
    r, w, h, clearance, ahead, still = (
        consts[0], consts[1], consts[2], consts[3], consts[4], consts[5]
    )  # fmt: skip
    n = rob.shape[0]
    m = obj.shape[0]
    groups = np.empty((m, 5))  # centre, unit heading, extent; in object order
    g = 0
    for j in range(m):
        if status[j] != CARRIED:
            continue
        first = -1  # the lowest-index holder gives the heading
        for i in range(n):
            if held[i] == j:
                first = i
                break
        if first < 0:
            continue
        cx = obj[j, 0]
        cy = obj[j, 1]
        vx = vel[first, 0]
        vy = vel[first, 1]
        speed = math.hypot(vx, vy)
        if speed < still:
            continue
        extent = radii[j]
        for i in range(first, n):
            if held[i] == j:
                e = math.hypot(rob[i, 0] - cx, rob[i, 1] - cy) + r
                if e > extent:
                    extent = e
        groups[g, 0] = cx
        groups[g, 1] = cy
        groups[g, 2] = vx / speed
        groups[g, 3] = vy / speed
        groups[g, 4] = extent
        g += 1
    if g == 0:
        return None
    goals = goals.copy()
    for i in range(n):
        if held[i] >= 0 or not active[i]:
            continue
        gx = goals[i, 0]
        gy = goals[i, 1]
        for k in range(g):
            cx = groups[k, 0]
            cy = groups[k, 1]
            ux = groups[k, 2]
            uy = groups[k, 3]
            extent = groups[k, 4]
            along = (gx - cx) * ux + (gy - cy) * uy
            side = -(gx - cx) * uy + (gy - cy) * ux  # left of the heading is positive
            half = extent + r + clearance
            if not (-extent <= along <= extent + ahead and abs(side) < half):
                continue
            sign = 1.0 if side >= 0 else -1.0
            nx = cx + along * ux - sign * half * uy
            ny = cy + along * uy + sign * half * ux
            if not (r <= nx <= w - r and r <= ny <= h - r):  # that side is outside: the other
                nx = cx + along * ux + sign * half * uy
                ny = cy + along * uy - sign * half * ux
            gx = min(max(nx, r), w - r)
            gy = min(max(ny, r), h - r)
        goals[i, 0] = gx
        goals[i, 1] = gy
    return goals
