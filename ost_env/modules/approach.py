"""Places around an object for a group, chosen by what is reachable, and the approach to them.

An object needing n >= 2 robots has n evenly spread places (slots) on a ring a little off its
rim. Which robot takes which slot is decided here, not by the protocol's slot numbers:

- **The ring's orientation** is fixed the first time a robot needs a place at the object: the
  bearing of that robot (usually the owner, which found it), turned by a fraction of one slot
  spacing so that as few slots as possible lie where a robot cannot stand (inside another
  object, or against a wall).
- **Two holders carry in line**: for an object needing two robots the ring is oriented by the
  object's way to its destination instead (the end of that line nearer the first robot), so
  the carried group is no wider than the object; holders side by side made it 2.4 times as
  wide, too wide for every gap in a dense scene (N = 2, M = 4, n_max = 2 in 8 m x 8 m,
  seed 258: the group circled the resting objects until truncation).
- **A robot's slot** is the free one (claimed by no other robot committed to the object now)
  nearest its own bearing from the object, so robots take the side they come from and do not
  cross in front of each other; slots where a robot cannot stand come last.
- **Going round**: a robot near the object whose slot is on another side does not head for it
  straight (navigation never repels a robot from its own goal object, so it would press into
  it): it follows an orbit outside the robots already standing at their places, a bounded arc
  at a time, then goes in radially.
- **Arrival**: a robot that reaches the object (it can grasp it) stands where it is: it
  takes the slot nearest its bearing, swapping claims with that slot's claimant if the
  claimant has not arrived (see :meth:`Approach._arrive`).
- **No headway**: a robot's remaining way is the arc of the orbit still to go (in its sense
  of going round) plus its radial distance from the ring. When it has not shrunk by
  :data:`HEADWAY_EPS` for :data:`PATIENCE` ticks, a robot going round the short way turns to
  go round the long way (the short way may be shut by a wall and the robots already there);
  otherwise it gives its slot up and takes the nearest free slot it has not tried at this
  object (remembered for the episode, so a robot that comes back tries another first). After
  :data:`MAX_REPICKS` such changes without arriving, its approach has *failed*: the motion
  module raises ``C-approach-failed`` for it (the scripts' rules X13, X14: a helper withdraws).

Everything here is a function of positions and robot indices: no randomness, deterministic.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from ost_env.capabilities.jit import kernel
from ost_env.world.physics import DELIVERED, World

__all__ = ["HEADWAY_EPS", "MAX_REPICKS", "PATIENCE", "Approach"]

PATIENCE = 120
"""Ticks without headway before a robot gives up its slot (12 s at the default tick, in which a
free robot covers 12 m): well past a pause while another robot passes, and several times below
the stall detector's threshold, so a wedged approach is undone before it counts as a stall."""

HEADWAY_EPS = 0.02
"""Metres a robot must gain on its best distance to its place to count as headway."""

MAX_REPICKS = 3
"""Changes (of sense or of slot) without arriving after which an approach has failed: two
slots, each both ways round, in at most 4 x PATIENCE ticks."""

ORBIT_CLEARANCE = 0.1
"""Extra gap (m) between the orbit and the robots standing at their places."""

ARC = math.radians(50.0)
"""The largest arc of the orbit a robot aims along at a time."""

ALIGNED = math.radians(30.0)
"""A robot within this angle of its slot's bearing goes in straight."""


def _wrap(angle: float) -> float:
    """The angle in (-pi, pi]."""
    return math.atan2(math.sin(angle), math.cos(angle))


class Approach:
    """Slot claims, ring orientations and headway of every robot; see the module docstring."""

    def __init__(self, world: World) -> None:
        self.world = world
        n = world.n_robots
        self._base: dict[int, float] = {}  # object -> ring orientation (radians)
        self._claims: dict[int, dict[int, int]] = {}  # object -> robot -> slot
        self._tried: dict[tuple[int, int], set[int]] = {}  # (robot, object) -> slots given up
        self._sense = [0] * n  # 0: round the short way, +-1: that sense
        self._of: dict[int, int] = {}  # robot -> the object of its claim
        self._best = [math.inf] * n
        self._since = [0] * n
        self._repicks = [0] * n
        self.failed = np.zeros(n, dtype=bool)

    # -- claims ----------------------------------------------------------------------------
    def release(self, robot: int) -> None:
        """The robot no longer approaches its object: free its slot and its history."""
        obj = self._of.pop(robot, None)
        if obj is not None:
            claims = self._claims.get(obj)
            if claims is not None:
                claims.pop(robot, None)
                if not claims:
                    del self._claims[obj]
        self._sense[robot] = 0
        self._best[robot] = math.inf
        self._since[robot] = 0
        self._repicks[robot] = 0
        self.failed[robot] = False

    def prune(self, members: dict[int, list[int]]) -> None:
        """Free the claims of robots whose job is no longer the claimed object."""
        for robot, obj in list(self._of.items()):
            if robot not in members.get(obj, ()):
                self.release(robot)

    # -- places ----------------------------------------------------------------------------
    def goal(self, robot: int, obj: int, n_slots: int) -> tuple[float, float]:
        """Where ``robot`` should head this tick to reach a place at ``obj`` (n_slots >= 2)."""
        if self._of.get(robot) != obj:
            self.release(robot)
        world = self.world
        rob, centre = world.robot_positions, world.object_positions
        px, py = rob.item(robot, 0), rob.item(robot, 1)
        ox, oy = centre.item(obj, 0), centre.item(obj, 1)
        r = world.params.robot_radius
        ring = world.object_radii.item(obj) + r + 0.05
        bearing = math.atan2(py - oy, px - ox)
        if obj not in self._base:
            self._base[obj] = self._orient(obj, self._facing(obj, bearing, n_slots), ring, n_slots)
        slot = self._claims.get(obj, {}).get(robot)
        if slot is None:
            slot = self._pick(robot, obj, bearing, ring, n_slots)
        arrived = world.can_grasp(robot, obj)
        if arrived:
            slot = self._arrive(robot, obj, bearing, slot, n_slots)
        angle = self._base[obj] + 2.0 * math.pi * slot / n_slots
        tx, ty = ox + ring * math.cos(angle), oy + ring * math.sin(angle)
        orbit = ring + 2.0 * r + ORBIT_CLEARANCE
        off = _wrap(angle - bearing)
        short = 1 if off >= 0 else -1
        sense = self._sense[robot] or short
        arc = (off * sense) % (2.0 * math.pi)  # still to go round, in the robot's sense
        radial = math.hypot(px - ox, py - oy)
        rounding = arc > ALIGNED and radial <= orbit + 1.0
        remaining = orbit * arc + abs(radial - ring)
        if arrived:  # at the object: no headway needed
            self._since[robot] = 0
        else:
            self._headway(robot, obj, bearing, ring, n_slots, remaining, -short if rounding else 0)
        if not rounding:
            return tx, ty
        # Round the object outside the robots at their places, a bounded arc at a time.
        step = bearing + sense * min(arc, ARC)
        wx, wy = ox + orbit * math.cos(step), oy + orbit * math.sin(step)
        p = world.params
        return min(max(wx, r), p.area_width - r), min(max(wy, r), p.area_height - r)

    def _arrive(self, robot: int, obj: int, bearing: float, slot: int, n_slots: int) -> int:
        """A robot at the object stands where it is: it takes the slot nearest its bearing,
        swapping claims with that slot's claimant unless the claimant is at the object too.

        Without this, a robot pushed against the object beside its own slot stands in another
        robot's place for good (it can grasp, so it never lacks headway) while that robot tries
        in vain to reach it and the group never forms."""
        base = self._base[obj]
        here = round(_wrap(bearing - base) * n_slots / (2.0 * math.pi)) % n_slots
        if here == slot:
            return slot
        claims = self._claims[obj]
        other = next((r for r, k in claims.items() if k == here and r != robot), None)
        if other is not None:
            if self.world.can_grasp(other, obj):
                return slot
            claims[other] = slot
            self._sense[other] = 0
            self._best[other] = math.inf
            self._since[other] = 0
        claims[robot] = here
        return here

    def _headway(
        self,
        robot: int,
        obj: int,
        bearing: float,
        ring: float,
        n_slots: int,
        remaining: float,
        long_way: int,
    ) -> None:
        """Track the remaining way; on no headway turn to ``long_way`` (the sense opposite to the
        short way's, 0 when not going round) if not tried yet, else change slot. Called for a
        robot not yet at the object."""
        if remaining < self._best[robot] - HEADWAY_EPS:
            self._best[robot] = remaining
            self._since[robot] = 0
            return
        self._since[robot] += 1
        if self._since[robot] < PATIENCE:
            return
        if self._repicks[robot] >= MAX_REPICKS:
            self.failed[robot] = True
            return
        self._repicks[robot] += 1
        self._best[robot] = math.inf
        self._since[robot] = 0
        if self._sense[robot] == 0 and long_way:
            self._sense[robot] = long_way
            return
        # Give the slot up and take the nearest free one not tried yet.
        self._sense[robot] = 0
        claims = self._claims[obj]
        self._tried.setdefault((robot, obj), set()).add(claims.pop(robot))
        self._pick(robot, obj, bearing, ring, n_slots)
        self._best[robot] = math.inf
        self._since[robot] = 0

    def _pick(self, robot: int, obj: int, bearing: float, ring: float, n_slots: int) -> int:
        claims = self._claims.setdefault(obj, {})
        taken = set(claims.values())
        tried = self._tried.get((robot, obj), set())
        base = self._base[obj]
        best: tuple[int, float, int] | None = None
        for k in range(n_slots):
            if k in taken:
                continue
            angle = base + 2.0 * math.pi * k / n_slots
            # Standable, untried slots first, then by angle from the robot's side.
            order = 2 * self._blocked(obj, angle, ring) + (k in tried)
            cost = (order, abs(_wrap(angle - bearing)), k)
            if best is None or cost < best:
                best = cost
        if best is not None:
            slot = best[2]
        else:  # more robots than slots (an extra helper): share the slot on its side
            slot = round(_wrap(bearing - base) * n_slots / (2.0 * math.pi)) % n_slots
        claims[robot] = slot
        self._of[robot] = obj
        return slot

    def _facing(self, obj: int, bearing: float, n_slots: int) -> float:
        """The bearing the ring is oriented by: the robot's own, but for two slots the one of
        the object's way to its destination and its opposite that is nearer the robot's."""
        if n_slots != 2:
            return bearing
        world = self.world
        (ox, oy), (dx, dy) = world.object_positions[obj], world.object_destinations[obj]
        way = math.atan2(float(dy) - float(oy), float(dx) - float(ox))
        back = way + math.pi
        return way if abs(_wrap(way - bearing)) <= abs(_wrap(back - bearing)) else back

    def _orient(self, obj: int, bearing: float, ring: float, n_slots: int) -> float:
        """The ring orientation nearest ``bearing`` with the fewest slots nobody can stand at."""
        spacing = 2.0 * math.pi / n_slots
        best = (n_slots + 1, 0.0, bearing)
        for k in (0, 1, -1, 2, -2, 3, -3):
            base = bearing + k * spacing / 8.0
            blocked = sum(self._blocked(obj, base + i * spacing, ring) for i in range(n_slots))
            cand = (blocked, abs(k), base)
            if cand[:2] < best[:2]:
                best = cand
        return best[2]

    def _blocked(self, obj: int, angle: float, ring: float) -> int:
        """1 if a robot at this place would overlap a wall or another object, else 0."""
        world = self.world
        p = world.params
        r = p.robot_radius
        ox, oy = world.object_positions.item(obj, 0), world.object_positions.item(obj, 1)
        x, y = ox + ring * math.cos(angle), oy + ring * math.sin(angle)
        if not (r <= x <= p.area_width - r and r <= y <= p.area_height - r):
            return 1
        return int(
            _overlaps(x, y, r, obj, world.object_positions, world.object_radii, world.object_status)
        )


@kernel
def _overlaps(
    x: float,
    y: float,
    r: float,
    obj: int,
    pos: NDArray[np.float64],
    rad: NDArray[np.float64],
    status: NDArray[np.int8],
) -> bool:
    """Whether a robot of radius ``r`` at (x, y) overlaps an object other than ``obj`` that
    is not delivered."""
    for j in range(pos.shape[0]):
        if (
            j != obj
            and status[j] != DELIVERED
            and math.hypot(x - pos[j, 0], y - pos[j, 1]) < rad[j] + r
        ):
            return True
    return False
