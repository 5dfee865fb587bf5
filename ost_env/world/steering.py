"""Steering of carried groups: where an object carried to its destination goes next.

A carried object and its holders form one rigid group that only translates (pivot joints in the
pymunk space, no rotation), so its free placements are those of one point, the object's centre,
among discs: member i (offset o_i from the centre, radius r_i) clears an obstacle disc (c, R)
iff the centre stays out of the disc at c - o_i of radius r_i + R, and clears the walls iff the
centre stays inside the area shrunk by the member's extent. The group steers that point with a
boundary-following rule (Lumelsky's Bug family), which cannot wedge in the notch between an
object and one of its holders the way a straight push or a potential field does:

- **go**: a stride of ``carry_speed * dt`` straight at the destination (the last one shortened
  to land on it), while that stride is *allowed*;
- **follow**: once blocked, remember the distance to the destination and walk along the
  blocking boundary, keeping it on the right: each tick try headings from 90 degrees right of
  the last one, turning left in steps of :data:`TURN`, and take the first allowed stride;
- go again once the straight stride is allowed and the group is at least a stride closer to its
  destination than where it was blocked, or when nothing is near any more.

A stride is allowed if it leaves every member at least :data:`CLEARANCE` from every obstacle
and wall, or at least does not bring it closer to one it is already nearer than that to (so a
group can slide along, or back away from, what it touches). Obstacles are the other
non-delivered objects and every robot that holds an object (a holder of a resting object is
pinned there; one of a carried group moves with it). Free robots are none: the group's contacts
push them aside and they steer clear of it themselves. If no heading is allowed the group
waits. Everything runs on Python floats in a fixed order: deterministic, one implementation for
every size.
"""

from __future__ import annotations

import math
from bisect import bisect_left, bisect_right
from collections.abc import Sequence
from dataclasses import dataclass

from ost_env.world.params import PhysicsParams

__all__ = ["CLEARANCE", "TURN", "GroupSteering"]

CLEARANCE = 0.05
"""Gap (m) a group keeps from obstacles and walls where it can."""
TURN = math.pi / 18
"""Heading step (10 degrees) of the boundary-following search."""
_HEADINGS = 36  # a whole turn of TURN steps


@dataclass
class _Track:
    """Per carried object: following a boundary or not, and since how far from the goal."""

    following: bool = False
    hit: float = math.inf  # distance to the destination where the group was blocked
    heading: float = 0.0


@dataclass(frozen=True)
class Group:
    """A carried group: object id, centre, destination, members (offset x, y, radius)."""

    obj: int
    x: float
    y: float
    gx: float
    gy: float
    members: tuple[tuple[float, float, float], ...]


class GroupSteering:
    """The velocity of each carried group, with its boundary-following memory."""

    def __init__(self, params: PhysicsParams) -> None:
        self.params = params
        self._tracks: dict[int, _Track] = {}

    def forget_all_but(self, carried: Sequence[int]) -> None:
        """Drop the memory of groups no longer carried (a new carry starts afresh)."""
        keep = set(carried)
        for j in [j for j in self._tracks if j not in keep]:
            del self._tracks[j]

    def steer(
        self, groups: Sequence[Group], discs: Sequence[tuple[float, float, float, int]]
    ) -> list[tuple[float, float]]:
        """Velocities of ``groups``. ``discs``: (x, y, radius, owner object id) of every
        obstacle, sorted; a group ignores those it owns (its own object and holders)."""
        p = self.params
        xs = [d[0] for d in discs]
        big = max((d[2] for d in discs), default=0.0)
        out: list[tuple[float, float]] = []
        for g in groups:
            # Obstacles near enough to matter this tick: within a stride plus the clearance of
            # some member, by x first (a strip of the sorted discs), then exactly.
            ext = max(math.hypot(ox, oy) + r for ox, oy, r in g.members)
            lim = ext + big + CLEARANCE + 2 * p.carry_speed * p.dt
            near = [
                d for d in discs[bisect_left(xs, g.x - lim) : bisect_right(xs, g.x + lim)]
                if d[3] != g.obj and math.hypot(d[0] - g.x, d[1] - g.y) < lim
            ]  # fmt: skip
            track = self._tracks.setdefault(g.obj, _Track())
            out.append(self._one(g, near, track))
        return out

    def _one(
        self, g: Group, near: list[tuple[float, float, float, int]], track: _Track
    ) -> tuple[float, float]:
        p = self.params
        dt = p.dt
        tx, ty = g.gx - g.x, g.gy - g.y
        dist = math.hypot(tx, ty)
        if dist <= 0.0:
            return 0.0, 0.0
        stride = p.carry_speed * dt
        # Shorten the last stride to land on the destination: never overshoot it.
        step = dist if dist < stride else stride
        ux, uy = tx / dist, ty / dist
        gaps = _Gaps(g, near, p)
        direct = gaps.allowed(ux * step, uy * step)
        goal_heading = math.atan2(uy, ux)
        if track.following and (
            not gaps.anything_near() or (direct and dist <= track.hit - stride)
        ):
            track.following = False
        if not track.following:
            if direct:
                track.heading = goal_heading
                return ux * step / dt, uy * step / dt
            # Blocked: turn left from the goal's heading, which puts the obstacle on the right.
            track.following, track.hit = True, dist
            start = goal_heading
        else:
            # Keep the boundary on the right: look from straight right, then turn left.
            start = track.heading - math.pi / 2
        for k in range(_HEADINGS):
            a = start + k * TURN
            vx, vy = math.cos(a) * stride, math.sin(a) * stride
            if gaps.allowed(vx, vy):
                track.heading = math.remainder(a, 2 * math.pi)
                return vx / dt, vy / dt
        return 0.0, 0.0


class _Gaps:
    """Member-to-obstacle and member-to-wall gaps of one group, and the stride test."""

    def __init__(
        self, g: Group, near: list[tuple[float, float, float, int]], p: PhysicsParams
    ) -> None:
        # Per pair: member centre x, y, obstacle x, y, touching distance, current gap.
        pairs: list[tuple[float, float, float, float, float, float]] = []
        walls: list[tuple[float, float, float, float, float]] = []
        for ox, oy, r in g.members:
            mx, my = g.x + ox, g.y + oy
            for cx, cy, cr, _ in near:
                touch = r + cr
                pairs.append((mx, my, cx, cy, touch, math.hypot(mx - cx, my - cy) - touch))
            # Gaps to the left, bottom, right and top walls.
            walls.append((mx, my, r, p.area_width - r, p.area_height - r))
        self._pairs, self._walls = pairs, walls

    def anything_near(self) -> bool:
        near = any(gap < 2 * CLEARANCE for *_, gap in self._pairs)
        return near or any(
            min(mx - r, my - r, fx - mx, fy - my) < 2 * CLEARANCE
            for mx, my, r, fx, fy in self._walls
        )

    def allowed(self, dx: float, dy: float) -> bool:
        for mx, my, cx, cy, touch, gap in self._pairs:
            new = math.hypot(mx + dx - cx, my + dy - cy) - touch
            if new < CLEARANCE and new < gap:
                return False
        for mx, my, r, fx, fy in self._walls:
            for old, new in ((mx - r, mx + dx - r), (my - r, my + dy - r),
                             (fx - mx, fx - mx - dx), (fy - my, fy - my - dy)):  # fmt: skip
                if new < CLEARANCE and new < old:
                    return False
        return True
