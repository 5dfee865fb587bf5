"""The physical units: robots, objects and walls in a pymunk 7 space.

Robots are dynamic discs (mass 1, infinite moment so they never spin) driven by setting their
velocity once per tick; the solver's contact response during the tick's substeps is what a bump
looks like. Objects are dynamic discs too, too heavy to move while they rest: robots cannot push
them, and they move only when carried. Four static segments close the area. Grasping, carried
groups (an object and its holders, held together by pivot joints, colliding with everything
else) and deliveries follow :mod:`ost_env.world.carrying`, which works on the World's buffers.
The World knows nothing of protocols, messages or agents; it needs no randomness.

Velocities go in and states come out through ``pymunk.batch``, one C call each per tick, because
per-body property access (~1.6 us each) would dominate the tick. Bodies are never removed from the
space (a delivered object only loses its collisions), so pymunk's body order, which the batch API
follows, stays the insertion order checked at construction (no body changes type either: that
would move it between Chipmunk's body lists). The speed check is one numpy reduction; the few
commands a rounding above top speed are scaled one by one.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any, TypeVar

import numpy as np
import pymunk
import pymunk.batch as pmb
from numpy.typing import NDArray

from ost_env.world.carrying import AT_ORIGIN, CARRIED, DELIVERED, REST_MASS, ROBOT_MASS, Carrying
from ost_env.world.generator import ObjectSpec
from ost_env.world.params import PhysicsParams

__all__ = ["AT_ORIGIN", "CARRIED", "DELIVERED", "World"]

_WALL_RADIUS = 1.0
# Pymunk's default slop (0.1 m) lets discs of radius 0.25 overlap by 40 %; keep contacts tight.
_COLLISION_SLOP = 0.002
# Share of an overlap the solver removes per substep. Chipmunk integrates positions before it
# resolves contacts, so each tick's fresh command drives a robot one substep into whatever it
# pushes; pymunk's default (10 % per 1/60 s) then leaves 4.5 cm of overlap on a wall and 11 cm
# between two robots pushing head-on. 60 % per substep keeps both under 5 mm.
_OVERLAP_FIX_PER_SUBSTEP = 0.6
# Solver iterations per substep. A free robot squeezed between a carried group (heavier than
# a robot) and a wall needs more than pymunk's default 10 to be pushed back inside: with 10 it
# overlapped the wall by 3.3 cm (over the 2.5 cm impact tolerance) in one episode of the stress
# grid (N = 7, n_max = 7, seed 12, before the approach's arrival rule), with 20 by none; the
# cost per tick is within measurement noise.
_SOLVER_ITERATIONS = 20
_FREE_ROBOT = pymunk.ShapeFilter()
_STATE_FIELDS = pmb.BodyFields.POSITION | pmb.BodyFields.VELOCITY
# Spare floats past the state records: pymunk grows (reallocs) an array it appends to once fewer
# than three free slots remain, and it must never realloc the numpy memory lent to it.
_STATE_SPARE = 16

_INT = (int, np.integer)
_A = TypeVar("_A", bound=np.ndarray[Any, Any])


def _readonly(a: _A) -> _A:
    v: _A = a.view()
    v.flags.writeable = False
    return v


class World:
    """Robots, objects and walls, stepped one tick at a time.

    Arrays exposed as properties are read-only views of buffers that ``step`` overwrites in place:
    copy them to keep a snapshot. Robot and object ids are indices 0..N-1 and 0..M-1.
    """

    def __init__(
        self,
        params: PhysicsParams,
        robot_starts: NDArray[np.float64],
        objects: Sequence[ObjectSpec],
    ) -> None:
        self.params = params
        starts = np.array(robot_starts, dtype=np.float64)
        if starts.ndim != 2 or starts.shape[1] != 2 or len(starts) < 1:
            raise ValueError(f"robot_starts must have shape (N, 2) with N >= 1, got {starts.shape}")
        n, m = len(starts), len(objects)
        self._n, self._m = n, m
        w, h, rr = params.area_width, params.area_height, params.robot_radius
        if not np.isfinite(starts).all() or not _inside(starts, rr, w, h):
            raise ValueError(f"robot_starts must lie in [r, size - r] (r = {rr}), got {starts}")

        self._obj_n = np.array([o.n_required for o in objects], dtype=np.int64)
        self._obj_r = np.array([params.object_radius(int(k)) for k in self._obj_n], dtype=float)
        self._obj_pos = np.array([o.location for o in objects], dtype=np.float64).reshape(m, 2)
        self._obj_dst = np.array([o.destination for o in objects], dtype=np.float64).reshape(m, 2)
        for j in range(m):
            if not _inside(self._obj_pos[j : j + 1], self._obj_r[j], w, h):
                raise ValueError(f"object {j} at {objects[j].location} does not fit in the area")

        self.space = pymunk.Space()
        self.space.collision_slop = _COLLISION_SLOP
        self.space.iterations = _SOLVER_ITERATIONS
        self.space.collision_bias = (1.0 - _OVERLAP_FIX_PER_SUBSTEP) ** (1.0 / params.substep_dt)
        self._add_walls(w, h)
        self._robot_shapes: list[pymunk.Circle] = []
        self._obj_shapes: list[pymunk.Circle] = []
        self.shape_robot: dict[pymunk.Shape, int] = {}
        self.shape_object: dict[pymunk.Shape, int] = {}
        bodies: list[pymunk.Body] = []
        for i, p in enumerate(starts):
            body = pymunk.Body(ROBOT_MASS, math.inf)
            body.position = (float(p[0]), float(p[1]))
            shape = pymunk.Circle(body, rr)
            shape.elasticity, shape.friction = 0.0, 0.0
            self.space.add(body, shape)
            self._robot_shapes.append(shape)
            self.shape_robot[shape] = i
            bodies.append(body)
        for j in range(m):
            body = pymunk.Body(REST_MASS, math.inf)
            body.position = (float(self._obj_pos[j, 0]), float(self._obj_pos[j, 1]))
            shape = pymunk.Circle(body, float(self._obj_r[j]))
            shape.elasticity, shape.friction = 0.0, 0.0
            # Each object owns group j + 1; its holders join it so they never fight the solver.
            shape.filter = pymunk.ShapeFilter(group=j + 1)
            self.space.add(body, shape)
            self._obj_shapes.append(shape)
            self.shape_object[shape] = j
            bodies.append(body)
        self._check_body_order(bodies)

        # Native-order command buffer handed to pymunk once: rows 0..N-1 robots, then objects,
        # then the static body (always zero). A short buffer would be read past its end.
        self._cmd = np.zeros((n + m + 1) * 2, dtype=np.float64)
        self._cmd_rows = self._cmd.reshape(n + m + 1, 2)
        self._cmd_buf = pmb.Buffer()
        self._cmd_buf.set_float_buf(self._cmd)
        # The state comes back into memory of ours, so reading it costs no conversion: pymunk
        # appends from the start after clear() and, with spare room, never reallocates.
        rows = n + m + 1
        self._state = np.zeros(rows * 4 + _STATE_SPARE, dtype=np.float64)
        self._state_buf = pmb.Buffer()
        self._state_buf.set_float_buf(self._state)
        st = self._state[: rows * 4].reshape(rows, 4)
        self._st_rob_pos, self._st_rob_vel = st[:n, 0:2], st[:n, 2:4]
        self._st_obj_pos = st[n:-1, 0:2]

        self._rob_pos = starts
        self._rob_vel = np.zeros((n, 2), dtype=np.float64)
        self._obj_vel = np.zeros((m, 2), dtype=np.float64)
        self._status = np.full(m, AT_ORIGIN, dtype=np.int8)
        self._moving = np.zeros(m, dtype=bool)
        self._spd = np.zeros(n, dtype=np.float64)
        self._held = np.full(n, -1, dtype=np.int64)
        self._offset = np.zeros((n, 2), dtype=np.float64)
        self._holders: list[set[int]] = [set() for _ in range(m)]
        self._n_holding = 0
        self._delivered_now: list[int] = []
        self._carrying = Carrying(
            params, self._cmd, self._rob_pos, self._obj_pos, self._obj_dst, self._obj_r,
            self._status, self._moving, self._held, self._offset, self._obj_shapes, self.space,
            bodies, self._delivered_now,
        )  # fmt: skip
        # Views made once: callers get the live buffers but cannot write into them.
        self._ro_rob_pos = _readonly(self._rob_pos)
        self._ro_rob_vel = _readonly(self._rob_vel)
        self._ro_obj_pos = _readonly(self._obj_pos)
        self._ro_obj_dst = _readonly(self._obj_dst)
        self._ro_obj_r = _readonly(self._obj_r)
        self._ro_obj_n = _readonly(self._obj_n)
        self._ro_status = _readonly(self._status)
        self._ro_moving = _readonly(self._moving)
        self._ro_held = _readonly(self._held)
        self._check_state_buffer()

    # ----------------------------------------------------------------- construction helpers
    def _add_walls(self, w: float, h: float) -> None:
        # Thick segments just outside the border, so their inner faces are the area's edges.
        r = _WALL_RADIUS
        corners = [(-r, -r), (w + r, -r), (w + r, h + r), (-r, h + r)]
        for a, b in zip(corners, corners[1:] + corners[:1], strict=True):
            seg = pymunk.Segment(self.space.static_body, a, b, r)
            seg.elasticity, seg.friction = 0.0, 0.0
            self.space.add(seg)

    def _check_body_order(self, bodies: list[pymunk.Body]) -> None:
        buf = pmb.Buffer()
        pmb.get_space_bodies(self.space, pmb.BodyFields.BODY_ID, buf)
        native = list(memoryview(buf.int_buf()).cast("P"))
        # Once it carries the walls, the space's static body is iterated too, last.
        if native != [b.id for b in bodies] + [self.space.static_body.id]:
            raise RuntimeError(
                "pymunk.batch does not iterate bodies in insertion order in this pymunk version; "
                "World's batched state exchange relies on it"
            )

    def _check_state_buffer(self) -> None:
        self._state_buf.clear()
        pmb.get_space_bodies(self.space, _STATE_FIELDS, self._state_buf)
        got = np.frombuffer(self._state_buf.float_buf(), dtype=np.float64)
        if got.ctypes.data != self._state.ctypes.data or len(got) + _STATE_SPARE != len(
            self._state
        ):
            raise RuntimeError(
                "pymunk.batch did not append the body states into the buffer lent to it; "
                "World's state read relies on it"
            )
        if not np.array_equal(self._st_rob_pos, self._rob_pos):
            raise RuntimeError("pymunk.batch does not lay out the state as position, velocity")

    # ----------------------------------------------------------------- read-only state
    @property
    def n_robots(self) -> int:
        """Number of robots N."""
        return self._n

    @property
    def n_objects(self) -> int:
        """Number of objects M."""
        return self._m

    @property
    def robot_positions(self) -> NDArray[np.float64]:
        """(N, 2) robot centres after the last step."""
        return self._ro_rob_pos

    @property
    def robot_velocities(self) -> NDArray[np.float64]:
        """(N, 2) robot velocities at the end of the last step, as the solver left them."""
        return self._ro_rob_vel

    @property
    def object_positions(self) -> NDArray[np.float64]:
        """(M, 2) object centres after the last step."""
        return self._ro_obj_pos

    @property
    def object_destinations(self) -> NDArray[np.float64]:
        """(M, 2) object destinations."""
        return self._ro_obj_dst

    @property
    def object_radii(self) -> NDArray[np.float64]:
        """(M,) object radii."""
        return self._ro_obj_r

    @property
    def object_n(self) -> NDArray[np.int64]:
        """(M,) number of robots each object needs."""
        return self._ro_obj_n

    @property
    def object_status(self) -> NDArray[np.int8]:
        """(M,) int8 of AT_ORIGIN, CARRIED or DELIVERED; changes on grasp, release and step."""
        return self._ro_status

    @property
    def object_moving(self) -> NDArray[np.bool_]:
        """(M,) whether each object was driven toward its destination during the last step (a
        carried group is driven even where a robot pinned in its way holds it up)."""
        return self._ro_moving

    @property
    def delivered_this_step(self) -> list[int]:
        """Ids of the objects that became DELIVERED during the last step, ascending."""
        return list(self._delivered_now)

    def holders(self, obj: int) -> frozenset[int]:
        """Robots currently holding object ``obj``."""
        return frozenset(self._holders[self._obj_id(obj)])

    @property
    def robot_holding(self) -> NDArray[np.int64]:
        """(N,) the object each robot holds, or -1 (read-only view)."""
        return self._ro_held

    def holding(self, robot: int) -> int | None:
        """Object that ``robot`` holds, or None."""
        j: int = self._held.item(self._robot_id(robot))
        return None if j < 0 else j

    def all_inside(self, tol: float | None = None) -> bool:
        """Whether every robot and every object lies wholly inside the area, up to ``tol``.

        The default tolerance is one substep's travel at top speed (2.5 cm by default): on
        impact a robot overlaps a wall by at most that before the solver pushes it back out.
        """
        if tol is None:
            tol = self.params.step_length / self.params.substeps
        w, h = self.params.area_width, self.params.area_height
        ok = _inside(self._rob_pos, self.params.robot_radius - tol, w, h)
        if self._m:
            lo, hi = self._obj_pos - self._obj_r[:, None], self._obj_pos + self._obj_r[:, None]
            ok = ok and bool((lo >= -tol).all() and (hi[:, 0] <= w + tol).all())
            ok = ok and bool((hi[:, 1] <= h + tol).all())
        return ok

    # ----------------------------------------------------------------- grasping
    def can_grasp(self, robot: int, obj: int) -> bool:
        """Whether ``robot`` holds nothing and its surface is within grasp margin of ``obj``'s.

        A DELIVERED object cannot be grasped; extra robots beyond ``n_required`` may grasp.
        """
        i, j = self._robot_id(robot), self._obj_id(obj)
        if self._held.item(i) >= 0 or self._status.item(j) == DELIVERED:
            return False
        # Python floats: behaviour modules ask this for many robots every tick.
        rob, pos = self._rob_pos, self._obj_pos
        dx, dy = rob.item(i, 0) - pos.item(j, 0), rob.item(i, 1) - pos.item(j, 1)
        gap = math.hypot(dx, dy) - self.params.robot_radius - self._obj_r.item(j)
        return gap <= self.params.grasp_margin

    def grasp(self, robot: int, obj: int) -> None:
        """Pin ``robot`` to ``obj`` at its present offset (a pivot joint: it keeps that place while
        the object rests or is carried); ValueError if not allowed."""
        i, j = self._robot_id(robot), self._obj_id(obj)
        if self._held[i] >= 0:
            raise ValueError(f"robot {i} already holds object {int(self._held[i])}")
        if not self.can_grasp(i, j):
            raise ValueError(
                f"robot {i} cannot grasp object {j}: status {int(self._status[j])}, surface gap "
                f"must be <= grasp_margin {self.params.grasp_margin}"
            )
        self._held[i] = j
        self._offset[i] = self._rob_pos[i] - self._obj_pos[j]
        self._holders[j].add(i)
        self._n_holding += 1
        self._robot_shapes[i].filter = pymunk.ShapeFilter(group=j + 1)
        self._carrying.attach(i, j)
        self._update_status(j)
        self._carrying.invalidate()

    def release(self, robot: int) -> None:
        """Let go of whatever ``robot`` holds (nothing happens if it holds nothing)."""
        i = self._robot_id(robot)
        j = int(self._held[i])
        if j < 0:
            return
        self._held[i] = -1
        self._holders[j].discard(i)
        self._n_holding -= 1
        self._robot_shapes[i].filter = _FREE_ROBOT
        self._carrying.detach(i)
        self._update_status(j)
        self._carrying.invalidate()
        if self._status[j] != CARRIED:
            # Stop it now: with no holders left, the carrying may not run to zero it.
            self._cmd_rows[self._n + j] = 0.0

    def _update_status(self, j: int) -> None:
        if self._status[j] != DELIVERED:
            enough = len(self._holders[j]) >= self._obj_n[j]
            status = CARRIED if enough else AT_ORIGIN
            if self._status[j] != status:
                self._status[j] = status
                self._carrying.weigh(j)

    # ----------------------------------------------------------------- stepping
    def step(self, desired_velocities: NDArray[np.float64]) -> None:
        """Advance one tick of ``dt`` in ``substeps`` solver substeps.

        ``desired_velocities`` (N, 2) drive the robots that hold nothing, clipped to ``speed``;
        holders ignore theirs. Raises ValueError on a wrong shape or a non-finite entry, before
        any state changes.
        """
        p = self.params
        v = np.asarray(desired_velocities, dtype=np.float64)
        if v.shape != (self._n, 2):
            raise ValueError(f"desired_velocities must have shape {(self._n, 2)}, got {v.shape}")
        # hypot neither overflows nor warns, so NaN or inf anywhere leaves a non-finite speed.
        spd = np.hypot(v[:, 0], v[:, 1], out=self._spd)
        top = float(spd.max())  # NaN if any speed is NaN: max propagates it
        if not math.isfinite(top):
            raise ValueError("desired_velocities must be finite")
        rob_cmd = self._cmd_rows[: self._n]
        rob_cmd[:] = v
        if top > p.speed:
            self._clip(spd)
        self._delivered_now.clear()
        if self._n_holding:
            self._carrying.command()
        else:
            self._carrying.stop()
        pmb.set_space_bodies(self.space, pmb.BodyFields.VELOCITY, self._cmd_buf)
        sub = p.substep_dt
        for _ in range(p.substeps):
            self.space.step(sub)
        self._read_state()
        # Only a moving object can arrive, and only a held one moves.
        if self._carrying.moving_ids:
            self._carrying.check_deliveries()

    def _clip(self, spd: NDArray[np.float64]) -> None:
        speed, cmd = self.params.speed, self._cmd
        # Navigation leaves a few speeds a rounding above the top: scale those one by one.
        for i in np.flatnonzero(spd > speed).tolist():
            f = speed / spd.item(i)
            cmd[2 * i], cmd[2 * i + 1] = cmd.item(2 * i) * f, cmd.item(2 * i + 1) * f

    def _read_state(self) -> None:
        self._state_buf.clear()
        pmb.get_space_bodies(self.space, _STATE_FIELDS, self._state_buf)
        np.copyto(self._rob_pos, self._st_rob_pos)
        np.copyto(self._rob_vel, self._st_rob_vel)
        if self._n_holding:
            # Objects move only while held, so their rows are stale-proof otherwise.
            np.copyto(self._obj_pos, self._st_obj_pos)

    # ----------------------------------------------------------------- id checks
    def _robot_id(self, robot: int) -> int:
        if isinstance(robot, bool) or not isinstance(robot, _INT):
            raise ValueError(f"robot id must be an int, got {robot!r}")
        if not 0 <= robot < self._n:
            raise ValueError(f"robot id must be in 0..{self._n - 1}, got {robot!r}")
        return int(robot)

    def _obj_id(self, obj: int) -> int:
        if isinstance(obj, bool) or not isinstance(obj, _INT):
            raise ValueError(f"object id must be an int, got {obj!r}")
        if not 0 <= obj < self._m:
            raise ValueError(f"object id must be in 0..{self._m - 1}, got {obj!r}")
        return int(obj)


def _inside(points: NDArray[np.float64], r: float, w: float, h: float) -> bool:
    """Whether discs of radius ``r`` centred at ``points`` lie inside [0, w] x [0, h]."""
    if not len(points):
        return True
    x, y = points[:, 0], points[:, 1]
    return bool((x >= r).all() and (x <= w - r).all() and (y >= r).all() and (y <= h - r).all())
