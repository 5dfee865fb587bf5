"""Free robots make way for carried groups: a goal in a group's path moves beside it.

Navigation never repels a robot from a place closer to an obstacle than its own goal is (so that
goals near walls and objects stay reachable). For a carried group that rule is wrong: the group
moves, so a free robot whose goal (home, resume point, sweep target) lies in the group's way
stands its ground there, the group's contact pushes it aside into whatever is beside it, and a
robot caught between a group and a wall stops the group for good (the steering treats free
robots as no obstacle, since they normally get out of the way).

So, before navigation, every free robot heading for a plain position goal (no goal object) whose
goal lies in the path of a carried group gets a goal beside that path instead: the path is the
band of half-width ``extent + robot_radius + YIELD_CLEARANCE`` along the group's heading (taken
from its holders' velocity), from the group's rear (``extent`` behind its centre) to
:data:`YIELD_AHEAD` ahead of its front. The new goal is the nearest point on the band's edge, on
the goal's side of the centre line, or on the other side where that lies outside the area. Once
the group has passed, the goal is the robot's own again. Deterministic: a function of positions,
velocities and indices only.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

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
    in which the goals of free active robots (holding nothing, no goal object) that lie in a
    carried group's path are moved to the edge of that path (see the module docstring)."""
    status = world.object_status
    if not (status == CARRIED).any():
        return goals
    p = world.params
    r = p.robot_radius
    w, h = p.area_width, p.area_height
    rob, vel = world.robot_positions, world.robot_velocities
    held = world.robot_holding.tolist()
    groups: list[tuple[float, float, float, float, float]] = []  # centre, heading, extent
    for j in np.flatnonzero(status == CARRIED).tolist():
        holders = sorted(world.holders(j))
        cx, cy = (float(v) for v in world.object_positions[j])
        vx, vy = (float(v) for v in vel[holders[0]])
        speed = math.hypot(vx, vy)
        if speed < _STILL:
            continue
        extent = float(world.object_radii[j])
        for i in holders:
            extent = max(extent, math.hypot(rob[i, 0] - cx, rob[i, 1] - cy) + r)
        groups.append((cx, cy, vx / speed, vy / speed, extent))
    if not groups:
        return goals
    goals = goals.copy()
    for i, j in enumerate(held):
        if j >= 0 or not active[i] or goal_objects[i] >= 0:
            continue
        gx, gy = float(goals[i, 0]), float(goals[i, 1])
        for cx, cy, ux, uy, extent in groups:
            along = (gx - cx) * ux + (gy - cy) * uy
            side = -(gx - cx) * uy + (gy - cy) * ux  # left of the heading is positive
            half = extent + r + YIELD_CLEARANCE
            if not (-extent <= along <= extent + YIELD_AHEAD and abs(side) < half):
                continue
            sign = 1.0 if side >= 0 else -1.0
            for s in (sign, -sign):
                nx = cx + along * ux - s * half * uy
                ny = cy + along * uy + s * half * ux
                if r <= nx <= w - r and r <= ny <= h - r:
                    break
            gx, gy = min(max(nx, r), w - r), min(max(ny, r), h - r)
        goals[i, 0], goals[i, 1] = gx, gy
    return goals
