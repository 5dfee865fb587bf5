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
  blocking boundary on the side that turns least from the destination's heading (the first
  allowed heading turning left, boundary on the right, or turning right, boundary on the
  left; left on a tie): each tick try headings from 90 degrees towards the boundary from the
  last one, turning away from it in steps of :data:`TURN`, and take the first allowed stride;
- **turn back**: a group following a boundary the long way round (along a wall, into a
  pocket) gets farther from its destination; once it is :data:`DETOUR` metres farther than
  where it was blocked, it follows the same boundary the other way, and the allowance doubles
  each time it turns back (a search that reaches every way round a boundary without going
  round the whole area first; seen: N = 5, n_max = 5, seed 0, a group blocked by an object
  and the top wall went round the whole area, 1,100 ticks without getting closer);
- **give way**: a group whose straight stride is blocked only by carried groups with higher
  object ids waits for them, up to :data:`GIVE_WAY` ticks, instead of following their
  boundary (dropping a boundary it was following: the straight way is clear of everything
  else). Two groups that each followed the other's boundary circled each other for ever
  (N = 3, M = 12, n_max = 3 in 10 m x 10 m, seed 10: two one-robot groups bound for nearby
  destinations, 8,000 ticks);
- **step aside**: while it waits, each of those groups whose members block that straight
  stride steps out of its way instead of steering for its own destination: square to the
  waiting group's heading, on the side it is on (turning from there the least that is allowed,
  never back towards that way), forgetting any boundary it followed. Going round was not
  enough where a group's destination lay under the waiting group: it followed that group's
  boundary and stayed in its way, the waiting group followed its boundary back once done
  waiting, and the two moved about together (N = 5, n_max = 5, seed 15, 1,146 ticks);
- go again once the straight stride is allowed and the group is at least a stride closer to its
  destination than where it was blocked, or when nothing is near any more; or, if only carried
  groups blocked it when this follow began (the straight stride was clear of the still
  obstacles and walls), once no carried group is near any more: they moved on, and the
  distance where it was blocked says nothing about the boundary it follows now. A group
  blocked near its destination by a passing group followed that group's boundary to two
  resting objects and circled them, never again that close (N = 5, n_max = 5, seed 111,
  7,746 ticks to truncation).

A stride is allowed if it leaves every member at least :data:`CLEARANCE` from every obstacle
and wall (:data:`SQUEEZE` for the straight stride towards the destination), or at least does
not bring it closer to one it is already nearer than that to (so a group can slide along, or
back away from, what it touches). Obstacles are the other non-delivered objects, every robot
that holds an object (a holder of a resting object is pinned there; one of a carried group
moves with it), and the free robots that cannot give way because they already touch something
else (:mod:`ost_env.world.cornered`; they count as still obstacles). Other free robots are
none: the group's contacts push them aside and they steer clear of it themselves. If no
heading is allowed the group waits. Everything runs on Python floats in a fixed order:
deterministic, one implementation for every size.
"""

from __future__ import annotations

import math
from bisect import bisect_left, bisect_right
from collections.abc import Sequence
from dataclasses import dataclass

from ost_env.world.params import PhysicsParams

__all__ = [
    "CLEARANCE",
    "DETOUR",
    "GIVE_WAY",
    "SQUEEZE",
    "TURN",
    "Box",
    "Disc",
    "Group",
    "GroupSteering",
    "Member",
]

CLEARANCE = 0.05
"""Gap (m) a group keeps from obstacles and walls where it can."""
DETOUR = 2.0
"""Metres a following group may get farther from its destination than where it was blocked
before it turns back (doubled at each turn)."""
GIVE_WAY = 50
"""Ticks a group waits for carried groups of higher ids blocking its way before it follows their
boundary (5 s at the default tick, in which a group covers 2.5 m)."""
SQUEEZE = 0.01
"""Gap (m) the straight stride towards the destination may leave (the boundary-following
strides keep :data:`CLEARANCE`), so a group goes straight through a gap that fits it with less
than two clearances to spare. Seen: N = 7, n_max = 7, seed 92, a group of four whose only way
to its destination in a corner was a corridor 9 cm wider than the group (between a resting
object and the right wall) followed the boundary of the corner's objects and walls for 7,885
ticks. Above the solver's contact jitter (under 5 mm): the group still touches nothing."""
TURN = math.pi / 18
"""Heading step (10 degrees) of the boundary-following search."""
_HEADINGS = 36  # a whole turn of TURN steps


@dataclass
class _Track:
    """Per carried object: following a boundary or not, and since how far from the goal."""

    following: bool = False
    hit: float = math.inf  # distance to the destination where the group was blocked
    heading: float = 0.0
    side: int = 1  # +1: the boundary on the right (turning left), -1: on the left
    detour: float = DETOUR  # how much farther than ``hit`` it may get before turning back
    waited: int = 0  # ticks it has given way to groups of higher ids in a row
    transient: bool = False  # blocked by carried groups alone when this follow began


Member = tuple[float, float, float]
"""A group member: offset x, y from the object's centre, radius."""
Box = tuple[float, float, float, float]
"""How far a group reaches from its centre to the left, bottom, right and top."""
Group = tuple[int, float, float, float, float, tuple[Member, ...], float, Box]
"""A carried group: object id, centre x, y, destination x, y, members (the object first), its
extent (the largest member distance plus radius from the centre) and its box."""
Disc = tuple[float, float, float, int]
"""An obstacle: centre x, y, radius, and the object it is or whose holder it is."""


class GroupSteering:
    """The velocity of each carried group, with its boundary-following memory."""

    def __init__(self, params: PhysicsParams) -> None:
        self.params = params
        self._tracks: dict[int, _Track] = {}
        # This tick: group -> (centre x, y, heading x, y) of a group of lower id waiting for it.
        self._make_way: dict[int, tuple[float, float, float, float]] = {}

    def forget_all_but(self, carried: Sequence[int]) -> None:
        """Drop the memory of groups no longer carried (a new carry starts afresh)."""
        keep = set(carried)
        for j in [j for j in self._tracks if j not in keep]:
            del self._tracks[j]

    def steer(
        self,
        groups: Sequence[Group],
        still: Sequence[Disc],
        still_xs: Sequence[float],
        moving: Sequence[Disc],
        biggest: float,
        backed: Sequence[tuple[float, float, int]] = (),
    ) -> list[tuple[float, float]]:
        """Velocities of ``groups``. Obstacles are ``still`` (sorted, with their x in
        ``still_xs``) and ``moving`` (sorted), of radius at most ``biggest``; a group ignores
        those it owns (its own object and holders). ``backed`` are the free robots that cannot
        give way (:func:`ost_env.world.cornered.cornered`: x, y, and the one group they may be
        pushed by, or -1 for none): obstacles like the still ones to every other group."""
        p = self.params
        moving_xs = [d[0] for d in moving]
        margin = biggest + CLEARANCE + 2 * p.carry_speed * p.dt
        watch = _watch(p)
        w, h = p.area_width, p.area_height
        hypot = math.hypot
        out: list[tuple[float, float]] = []
        self._make_way.clear()
        for g in groups:
            j, x, y, box = g[0], g[1], g[2], g[7]
            # Obstacles near enough to matter this tick: within two strides plus the clearance
            # of some member, by x first (a strip of the sorted discs), then exactly.
            lim = g[6] + margin
            lo, hi = x - lim, x + lim
            near = [
                d for d in still[bisect_left(still_xs, lo) : bisect_right(still_xs, hi)]
                if hypot(d[0] - x, d[1] - y) < lim
            ]  # fmt: skip
            others = [
                d for d in moving[bisect_left(moving_xs, lo) : bisect_right(moving_xs, hi)]
                if d[3] != j and hypot(d[0] - x, d[1] - y) < lim
            ]  # fmt: skip
            if backed:
                rr = p.robot_radius
                near += [
                    (bx, by, rr, -1) for bx, by, b in backed
                    if b != j and hypot(bx - x, by - y) < lim
                ]  # fmt: skip
            walls = min(x - box[0], y - box[1], w - x - box[2], h - y - box[3]) < watch
            track = self._tracks.get(j)
            if track is None:
                track = self._tracks[j] = _Track()
            out.append(self._one(g, near, others, walls, track))
        return out

    def _one(
        self, g: Group, still: list[Disc], others: list[Disc], walls: bool, track: _Track
    ) -> tuple[float, float]:
        """The velocity of group ``g`` among ``still`` obstacles and the members of ``others``
        (other carried groups)."""
        p = self.params
        near = still + others
        dt = p.dt
        tx, ty = g[3] - g[1], g[4] - g[2]
        dist = math.hypot(tx, ty)
        if dist <= 0.0:
            return 0.0, 0.0
        stride = p.carry_speed * dt
        # Shorten the last stride to land on the destination: never overshoot it.
        step = dist if dist < stride else stride
        ux, uy = tx / dist, ty / dist
        goal_heading = math.atan2(uy, ux)
        if not near and not walls:
            # Nothing within reach of a stride: every stride is allowed and nothing is near.
            track.following, track.heading = False, goal_heading
            return ux * step / dt, uy * step / dt
        gaps = _Gaps(g, near, walls, p)
        j = g[0]
        way = self._make_way.get(j)
        if way is not None:
            return self._step_aside(gaps, way, track, stride)
        dx, dy = ux * step, uy * step
        direct = gaps.allowed(dx, dy, SQUEEZE)
        if not direct and track.waited < GIVE_WAY and others:
            # Blocked only by groups of higher ids? Wait for them, and they step aside. A
            # boundary this group was following is dropped: the straight way is clear of
            # everything else.
            ahead = [d for d in others if d[3] < j]
            if _Gaps(g, still + ahead, walls, p).allowed(dx, dy, SQUEEZE):
                track.waited += 1
                track.following = False
                for other in sorted({d[3] for d in others if d[3] > j}):
                    theirs = [d for d in others if d[3] == other]
                    if not _Gaps(g, theirs, False, p).allowed(dx, dy, SQUEEZE):
                        self._make_way.setdefault(other, (g[1], g[2], ux, uy))
                return 0.0, 0.0
        if track.following and (
            not gaps.anything_near()
            or (direct and dist <= track.hit - stride)
            or (track.transient and not _Gaps(g, others, False, p).anything_near())
        ):
            track.following = False
        if not track.following:
            if direct:
                track.heading, track.waited = goal_heading, 0
                return dx / dt, dy / dt
            # Blocked: follow the boundary on the side that turns least from the goal's heading.
            left = _first_allowed(gaps, goal_heading, 1, stride)
            right = _first_allowed(gaps, goal_heading, -1, stride)
            if left is None and right is None:
                return 0.0, 0.0
            side = 1 if right is None or (left is not None and left <= right) else -1
            track.following, track.hit, track.side, track.detour = True, dist, side, DETOUR
            # Blocked by carried groups alone (the straight stride clears the still obstacles
            # and walls): they move on, and the hit distance means nothing once they have.
            track.transient = _Gaps(g, still, walls, p).allowed(dx, dy, SQUEEZE)
            start = goal_heading
        else:
            if dist > track.hit + track.detour:
                # The long way round: follow the same boundary the other way.
                track.side, track.detour = -track.side, 2.0 * track.detour
                track.heading += math.pi
            # Keep the boundary on its side: look from straight towards it, then turn away.
            start = track.heading - track.side * math.pi / 2
        k = _first_allowed(gaps, start, track.side, stride)
        if k is None:
            return 0.0, 0.0
        a = start + track.side * k * TURN
        track.heading = math.remainder(a, 2 * math.pi)
        return math.cos(a) * stride / dt, math.sin(a) * stride / dt

    def _step_aside(
        self,
        gaps: _Gaps,
        way: tuple[float, float, float, float],
        track: _Track,
        stride: float,
    ) -> tuple[float, float]:
        """A stride out of the straight way of a group of lower id that waits for this one:
        square to that way, on the side of it this group is on, turning from there the least
        that is allowed; none allowed, it stands. Its boundary memory is dropped: once out of
        the way it decides afresh."""
        track.following = False
        cx, cy, ux, uy = way
        x, y = gaps.centre
        left = -(x - cx) * uy + (y - cy) * ux >= 0.0
        start = math.atan2(ux, -uy) if left else math.atan2(-ux, uy)
        best: tuple[int, float] | None = None
        for side in (1, -1):
            k = _first_allowed(gaps, start, side, stride)
            if k is not None and (best is None or k < best[0]):
                best = (k, start + side * k * TURN)
        if best is None or best[0] * TURN >= math.pi / 2:
            return 0.0, 0.0  # every way out of its way turns back into it
        a = best[1]
        track.heading = math.remainder(a, 2 * math.pi)
        return math.cos(a) * stride / self.params.dt, math.sin(a) * stride / self.params.dt


def _first_allowed(gaps: _Gaps, start: float, side: int, stride: float) -> int | None:
    """The least k for which the stride at heading ``start + side * k * TURN`` is allowed."""
    for k in range(_HEADINGS):
        a = start + side * k * TURN
        if gaps.allowed(math.cos(a) * stride, math.sin(a) * stride):
            return k
    return None


class _Gaps:
    """Member-to-obstacle and member-to-wall gaps of one group, and the stride test.

    Only gaps below ``CLEARANCE + stride`` (and ``2 * CLEARANCE``, what "near" means) are kept:
    a wider one can neither fall below the clearance in one stride nor count as near, so
    dropping it changes no answer.
    """

    def __init__(self, g: Group, near: list[Disc], walls: bool, p: PhysicsParams) -> None:
        watch = _watch(p)
        # Per pair: member centre x, y minus obstacle centre x, y; touching distance; gap.
        pairs: list[tuple[float, float, float, float]] = []
        # Per wall and member: axis (0 x, 1 y), sign of the gap's change with that coordinate,
        # and the gap.
        sides: list[tuple[int, float, float]] = []
        hypot = math.hypot
        x, y = g[1], g[2]
        for ox, oy, r in g[5]:
            mx, my = x + ox, y + oy
            for cx, cy, cr, _ in near:
                touch = r + cr
                gap = hypot(mx - cx, my - cy) - touch
                if gap < watch:
                    pairs.append((mx - cx, my - cy, touch, gap))
            if not walls:
                continue  # the whole group's box is clear of the walls
            for axis, sign, gap in ((0, 1.0, mx - r), (1, 1.0, my - r),
                                    (0, -1.0, p.area_width - r - mx),
                                    (1, -1.0, p.area_height - r - my)):  # fmt: skip
                if gap < watch:
                    sides.append((axis, sign, gap))
        self._pairs, self._walls = pairs, sides
        self.centre = (x, y)

    def anything_near(self) -> bool:
        near = 2 * CLEARANCE
        return any(gap < near for *_, gap in self._pairs) or any(
            gap < near for *_, gap in self._walls
        )

    def allowed(self, dx: float, dy: float, clearance: float = CLEARANCE) -> bool:
        for rx, ry, touch, gap in self._pairs:
            new = math.hypot(rx + dx, ry + dy) - touch
            if new < clearance and new < gap:
                return False
        for axis, sign, gap in self._walls:
            new = gap + sign * (dy if axis else dx)
            if new < clearance and new < gap:
                return False
        return True


def _watch(p: PhysicsParams) -> float:
    """Gaps at or above this can neither fall below the clearance in one stride nor be near."""
    return max(CLEARANCE + p.carry_speed * p.dt, 2 * CLEARANCE)
