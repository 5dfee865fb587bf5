"""Carrying: held objects and their holders as rigid groups, their commands, and delivery.

Every object is a dynamic pymunk body with infinite moment (it never turns). At rest it weighs
:data:`REST_MASS`, so much that no contact moves it by a representable amount: robots and
carried groups cannot push it. A robot that grasps is pinned to the object, at the offset where
it grasped, by a pivot joint, and stops colliding with that object. An object held by at least
its ``n_required`` robots is carried: it gets a moderate mass (see
:data:`CARRIED_MASS_PER_SPEED_RATIO`) and, with its holders, forms one rigid group that moves
toward its destination at ``carry_speed``, steered round obstacles by
:mod:`ost_env.world.steering`. The group collides with resting objects, other robots and the
walls, which stop or deflect it; it never passes through them. Within ``delivery_tolerance`` of
the destination the object is delivered: it stops, is immovable again and stops colliding.

:class:`Carrying` works on buffers that :class:`ost_env.world.physics.World` owns and lends it
(the command table, object positions, per-object status and per-robot grasp arrays), in place.
Who holds and carries what changes only on grasp, release and delivery, so it keeps a digest of
that (the carry plan) until the World calls :meth:`Carrying.invalidate`.
"""

from __future__ import annotations

import math

import numpy as np
import pymunk
from numpy.typing import NDArray

from ost_env.world.cornered import cornered
from ost_env.world.params import PhysicsParams
from ost_env.world.steering import Box, Disc, Group, GroupSteering, Member

__all__ = [
    "AT_ORIGIN",
    "CARRIED",
    "CARRIED_MASS_PER_SPEED_RATIO",
    "DELIVERED",
    "REST_MASS",
    "Carrying",
]

AT_ORIGIN = 0
"""Resting, not delivered: at its origin unless it was carried and then let go part-way."""
CARRIED = 1
"""Held by at least ``n_required`` robots, so it moves toward its destination."""
DELIVERED = 2
"""Within tolerance of its destination; immobile and collides with nothing."""

REST_MASS = 1e30
"""Mass of an object that is not carried. A robot (mass 1) or a carried group pressing on it
changes its velocity by ~1e-29 m/s at most, its position by ~1e-30 m per substep: far below the
rounding step of any coordinate in the area (~1e-16 m), so it stays exactly where it is, while
the solver treats it as an immovable body. (Chipmunk needs a finite mass for
a dynamic body; kinematic bodies do not collide with one another, and switching a body's type
reorders pymunk's body list, which the World's batched state exchange relies on.)"""
ROBOT_MASS = 1.0
"""Mass of a robot that holds nothing."""
CARRIED_MASS_PER_SPEED_RATIO = 20.0
"""A carried object, and each robot while it holds, weighs this many free robots per ``speed /
carry_speed`` (40 by default). A free robot ramming a group from behind at top speed then adds
less than ``(speed - carry_speed) / (1 + mass)``, under 5 % of ``carry_speed``, to the group's
speed, and bumping a holder it moves the holder less than 1/40 of the overlap; the group still
yields to what cannot yield (resting objects, walls, a robot pinned against them)."""

_NO_COLLISION = pymunk.ShapeFilter(categories=0, mask=0)


class Carrying:
    """The carry plan, the groups' commands and the delivery check of one World.

    Every array passed in is the World's own buffer, read and written in place, never replaced:
    ``cmd`` the flat native-order command table (robots, objects, static body), ``obj_pos``
    the object positions of the last read, ``status`` and ``moving`` per object, ``held`` and
    ``offset`` per robot. ``delivered`` is the World's list of this step's deliveries, which it
    clears and this appends to.
    """

    def __init__(
        self,
        params: PhysicsParams,
        cmd: NDArray[np.float64],
        rob_pos: NDArray[np.float64],
        obj_pos: NDArray[np.float64],
        obj_dst: NDArray[np.float64],
        obj_r: NDArray[np.float64],
        status: NDArray[np.int8],
        moving: NDArray[np.bool_],
        held: NDArray[np.int64],
        offset: NDArray[np.float64],
        obj_shapes: list[pymunk.Circle],
        space: pymunk.Space,
        bodies: list[pymunk.Body],
        delivered: list[int],
    ) -> None:
        self.params = params
        self._n, self._m = len(held), len(status)
        self._cmd = cmd
        self._cmd_rows = cmd.reshape(-1, 2)
        self._rob_pos = rob_pos
        self._obj_pos, self._obj_dst, self._obj_r = obj_pos, obj_dst, obj_r
        self._steering = GroupSteering(params)
        self._status, self._moving = status, moving
        self._held, self._offset = held, offset
        self._obj_shapes = obj_shapes
        self._space = space
        self._rob_bodies, self._obj_bodies = bodies[: self._n], bodies[self._n :]
        self._joints: list[pymunk.PivotJoint | None] = [None] * self._n
        self._carried_mass = CARRIED_MASS_PER_SPEED_RATIO * params.speed / params.carry_speed
        self._delivered = delivered
        # Objects commanded to move this step: only they can arrive, and the World asks.
        self.moving_ids: list[int] = []
        self._plan_ok = False
        # The plan: carried objects (id, destination x, y, members, extent, box); obstacles
        # (see _make_plan); per holder its command index and the carried-list slot of its
        # object, or -1 if that object is not carried (the holder then stands still).
        self._carried: list[tuple[int, float, float, tuple[Member, ...], float, Box]] = []
        self._biggest = 0.0  # radius of the largest obstacle disc
        self._still: list[Disc] = []
        self._still_xs: list[float] = []
        self._moving_objs: list[tuple[int, float]] = []
        self._moving_holders: list[tuple[int, int]] = []
        self._free: list[int] = []
        self._holder_rows: list[tuple[int, int]] = []

    def attach(self, robot: int, obj: int) -> None:
        """Pin ``robot`` to ``obj`` at its grasp offset (already in the offset buffer)."""
        ox, oy = self._offset[robot].tolist()
        joint = pymunk.PivotJoint(self._obj_bodies[obj], self._rob_bodies[robot], (ox, oy), (0, 0))
        # The contacts' correction rate, so a holder is held as firmly as a wall holds a robot;
        # pulled back at no more than carry speed, so a jostled holder is never flung.
        joint.error_bias = self._space.collision_bias
        joint.max_bias = self.params.carry_speed
        self._space.add(joint)
        self._joints[robot] = joint
        # A holder is part of a heavy group: a free robot bumping it is pushed off, instead of
        # pushing the holder off its place (the solver's overlap correction goes by mass).
        self._rob_bodies[robot].mass = self._carried_mass
        self._plan_ok = False

    def detach(self, robot: int) -> None:
        """Unpin ``robot`` (nothing happens if it is not pinned)."""
        joint = self._joints[robot]
        if joint is not None:
            self._space.remove(joint)
            self._joints[robot] = None
            self._rob_bodies[robot].mass = ROBOT_MASS
        self._plan_ok = False

    def weigh(self, obj: int) -> None:
        """Give ``obj`` the mass of its status: call whenever the status changes."""
        body = self._obj_bodies[obj]
        if self._status[obj] == CARRIED:
            body.mass = self._carried_mass
            return
        body.mass = REST_MASS
        # It was carried until now. Chipmunk keeps the position correction its solver computed
        # in the last substep (v_bias, which pymunk does not expose) and adds it in the next
        # step's first position update, whatever velocity the command sets: a delivered object
        # with neither joints nor collisions drifted ~1e-5 m in the tick after its delivery. A
        # position update of zero length moves nothing (p + (v + v_bias) * 0 is p exactly) and
        # clears that correction. (Its velocity is zeroed by its command row.)
        pymunk.Body.update_position(body, 0.0)

    def invalidate(self) -> None:
        """Forget the carry plan: call on every grasp and release."""
        self._plan_ok = False

    def stop(self) -> None:
        """Mark no object as moving: nobody holds anything this step."""
        if self.moving_ids:
            self._set_moving([])

    def _make_plan(self) -> None:
        held = self._held.tolist()
        off = self._offset.tolist()
        radius = self._obj_r.tolist()
        status = self._status.tolist()
        rr = self.params.robot_radius
        members: list[list[Member]] = [[(0.0, 0.0, r)] for r in radius]
        for i, j in enumerate(held):
            if j >= 0:
                members[j].append((off[i][0], off[i][1], rr))
        dst = self._obj_dst.tolist()
        carried = [j for j, s in enumerate(status) if s == CARRIED]
        slot = {j: k for k, j in enumerate(carried)}
        self._carried = [(j, dst[j][0], dst[j][1], tuple(members[j]), *_reach(members[j]))
                         for j in carried]  # fmt: skip
        self._steering.forget_all_but(carried)
        holding = [(i, j) for i, j in enumerate(held) if j >= 0]
        # Obstacles that stand still while this plan holds: resting objects (exactly) and the
        # robots pinned to them or to delivered ones (within the grip tolerance), where they
        # are now; and those that move: carried objects and their holders.
        pos, rob = self._obj_pos.tolist(), self._rob_pos.tolist()
        still: list[Disc] = [(pos[j][0], pos[j][1], radius[j], j) for j, s in enumerate(status)
                             if s == AT_ORIGIN]  # fmt: skip
        still += [(rob[i][0], rob[i][1], rr, j) for i, j in holding if j not in slot]
        still.sort()
        self._still, self._still_xs = still, [d[0] for d in still]
        self._moving_objs = [(j, radius[j]) for j in carried]
        self._moving_holders = [(i, j) for i, j in holding if j in slot]
        self._free = [i for i, j in enumerate(held) if j < 0]
        live = [r for j, r in enumerate(radius) if status[j] != DELIVERED]
        self._biggest = max([*live, rr] if holding else [*live, 0.0])
        self._holder_rows = [(2 * i, slot.get(j, -1)) for i, j in holding]
        self._plan_ok = True

    def _set_moving(self, ids: list[int]) -> None:
        if ids != self.moving_ids:
            mv = self._moving
            for j in self.moving_ids:
                mv[j] = False
            for j in ids:
                mv[j] = True
            self.moving_ids = ids

    def command(self) -> None:
        """Write the commands of carried objects and of every holder; at least one robot holds."""
        if not self._plan_ok:
            self._make_plan()
        cmd, base = self._cmd, 2 * self._n
        vel: list[tuple[float, float]] = []
        moving: list[int] = []
        if self._carried:
            pos = self._obj_pos.tolist()
            rob = self._rob_pos.tolist()
            rr = self.params.robot_radius
            moving_discs: list[Disc] = [(pos[j][0], pos[j][1], r, j) for j, r in self._moving_objs]
            moving_discs += [(rob[i][0], rob[i][1], rr, j) for i, j in self._moving_holders]
            moving_discs.sort()
            groups: list[Group] = [(j, pos[j][0], pos[j][1], gx, gy, mem, ext, box)
                                   for j, gx, gy, mem, ext, box in self._carried]  # fmt: skip
            free = [rob[i] for i in self._free]
            w, h = self.params.area_width, self.params.area_height
            backed = cornered(
                free, rr, self._still, self._still_xs, moving_discs, self._biggest, w, h
            )
            vel = self._steering.steer(
                groups, self._still, self._still_xs, moving_discs, self._biggest, backed
            )
            for (j, *_), (vx, vy) in zip(self._carried, vel, strict=True):
                c = base + 2 * j
                cmd[c], cmd[c + 1] = vx, vy
                if vx != 0.0 or vy != 0.0:
                    moving.append(j)
        # A holder moves with its group; the joint keeps it at its place. A holder of an object
        # that is not carried stands still (its joint pins it to the resting object).
        rest = (0.0, 0.0)
        for c, k in self._holder_rows:
            cmd[c], cmd[c + 1] = vel[k] if k >= 0 else rest
        self._set_moving(moving)

    def check_deliveries(self) -> None:
        """Deliver every moving object now within tolerance of its destination."""
        pos, dst = self._obj_pos, self._obj_dst
        tol = self.params.delivery_tolerance
        hypot = math.hypot
        done = [
            j
            for j in self.moving_ids
            if hypot(dst.item(j, 0) - pos.item(j, 0), dst.item(j, 1) - pos.item(j, 1)) <= tol
        ]
        for j in done:
            self._status[j] = DELIVERED
            self._obj_shapes[j].filter = _NO_COLLISION
            self.weigh(j)
            self._cmd_rows[self._n + j] = 0.0
            self._delivered.append(j)
        if done:
            self._plan_ok = False


def _reach(members: list[Member]) -> tuple[float, Box]:
    """A group's extent (farthest member surface from the centre) and box (left, bottom, right,
    top reach from the centre)."""
    ext = max(math.hypot(ox, oy) + r for ox, oy, r in members)
    box = (max(r - ox for ox, _, r in members), max(r - oy for _, oy, r in members),
           max(ox + r for ox, _, r in members), max(oy + r for _, oy, r in members))  # fmt: skip
    return ext, box
