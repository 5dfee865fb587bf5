"""The physical units: robots, objects and walls in a pymunk 7 space.

Robots are dynamic discs (mass 1, infinite moment so they never spin) driven by setting their
velocity once per tick; the solver's contact response during the tick's substeps is what a bump
looks like. Objects are kinematic discs: robots cannot push them, and they move only when carried.
Four static segments close the area. An object held by at least its ``n_required`` robots moves
straight to its destination at ``carry_speed``; its holders ride along at the offset where they
grasped it. Within ``delivery_tolerance`` of the destination it is delivered: it stops and stops
colliding. The World knows nothing of protocols, messages or agents; it needs no randomness.

Velocities go in and states come out through ``pymunk.batch``, one C call each per tick, because
per-body property access (~1.6 us each) would dominate the tick. Bodies are never removed from the
space (a delivered object only loses its collisions), so pymunk's body order, which the batch API
follows, stays the insertion order checked at construction. Who holds and carries what changes
only on grasp, release and delivery, so the step keeps a digest of it (the carry plan) and, with
few holders, does the carrying arithmetic on Python floats: at small N numpy's per-call overhead,
not arithmetic, is the cost. Either path performs the same float64 operations in the same order.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any, TypeVar

import numpy as np
import pymunk
import pymunk.batch as pmb
from numpy.typing import NDArray

from ost_env.world.generator import ObjectSpec
from ost_env.world.params import PhysicsParams

__all__ = ["AT_ORIGIN", "CARRIED", "DELIVERED", "World"]

AT_ORIGIN = 0
"""Resting, not delivered: at its origin unless it was carried and then let go part-way."""
CARRIED = 1
"""Held by at least ``n_required`` robots, so it moves toward its destination."""
DELIVERED = 2
"""Within tolerance of its destination; immobile and collides with nothing."""

_WALL_RADIUS = 1.0
# Pymunk's default slop (0.1 m) lets discs of radius 0.25 overlap by 40 %; keep contacts tight.
_COLLISION_SLOP = 0.002
# Share of an overlap the solver removes per substep. Chipmunk integrates positions before it
# resolves contacts, so each tick's fresh command drives a robot one substep into whatever it
# pushes; pymunk's default (10 % per 1/60 s) then leaves 4.5 cm of overlap on a wall and 11 cm
# between two robots pushing head-on. 60 % per substep keeps both under 5 mm.
_OVERLAP_FIX_PER_SUBSTEP = 0.6
_NO_COLLISION = pymunk.ShapeFilter(categories=0, mask=0)
_FREE_ROBOT = pymunk.ShapeFilter()
_STATE_FIELDS = pmb.BodyFields.POSITION | pmb.BodyFields.VELOCITY
# Spare floats past the state records: pymunk grows (reallocs) an array it appends to once fewer
# than three free slots remain, and it must never realloc the numpy memory lent to it.
_STATE_SPARE = 16
# Up to this many holders the carrying arithmetic runs on Python floats (about 1 us per holder);
# beyond it the array path wins, whose ~30 numpy calls cost ~50 us whatever the count.
_SCALAR_HOLDERS = 24
# Up to this many robots the speed check and clipping run on Python floats as well.
_SCALAR_ROBOTS = 32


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
        self.space.collision_bias = (1.0 - _OVERLAP_FIX_PER_SUBSTEP) ** (1.0 / params.substep_dt)
        self._add_walls(w, h)
        self._robot_shapes: list[pymunk.Circle] = []
        self._obj_shapes: list[pymunk.Circle] = []
        self.shape_robot: dict[pymunk.Shape, int] = {}
        self.shape_object: dict[pymunk.Shape, int] = {}
        bodies: list[pymunk.Body] = []
        for i, p in enumerate(starts):
            body = pymunk.Body(1.0, math.inf)
            body.position = (float(p[0]), float(p[1]))
            shape = pymunk.Circle(body, rr)
            shape.elasticity, shape.friction = 0.0, 0.0
            self.space.add(body, shape)
            self._robot_shapes.append(shape)
            self.shape_robot[shape] = i
            bodies.append(body)
        for j in range(m):
            body = pymunk.Body(body_type=pymunk.Body.KINEMATIC)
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
        # Who carries what changes only on grasp, release and delivery; the step reuses this
        # digest of it until one of them clears _plan_ok.
        self._plan_ok = False
        # Scalar path: (cmd index, object, destination x, y, slot) per carried object and
        # (cmd index, object, offset x, y, robot slot, object slot) per holder, where a slot
        # indexes the x, y pairs that _plan_xy gathers from the state table.
        self._carried_plan: list[tuple[int, int, float, float, int]] = []
        self._pairs: list[tuple[int, int, float, float, int, int]] = []
        self._plan_xy = np.zeros(0, dtype=np.intp)
        # Array path: the same digest as index and coordinate vectors (see _make_plan).
        none, empty = np.zeros(0, dtype=np.intp), np.zeros(0, dtype=np.float64)
        self._plan_x, self._plan_y, self._carried_idx = none, none, none
        self._cmd_carried_x, self._cmd_holder_x, self._cmd_held_x = none, none, none
        self._carried_dst_x, self._carried_dst_y = empty, empty
        self._holder_off_x, self._holder_off_y = empty, empty
        self._moving_ids: list[int] = []
        # Rounding leaves the squared distance and hypot within ~1e-16 of exact, so outside a
        # 1e-9 band around tol**2 the square decides as hypot would. Near float's range limits
        # that no longer holds, and hypot decides every case.
        tol = params.delivery_tolerance
        band = (tol * tol * (1.0 - 1e-9), tol * tol * (1.0 + 1e-9))
        self._tol2_band = band if 1e-100 < tol < 1e100 else (-1.0, math.inf)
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
        """(M,) whether each object moved during the last step."""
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
        """Attach ``robot`` to ``obj`` at its present offset; ValueError if not allowed."""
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
        self._update_status(j)
        self._plan_ok = False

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
        self._update_status(j)
        self._plan_ok = False
        if self._status[j] != CARRIED:
            # Stop it now: with no holders left, _command_carriers may not run to zero it.
            self._cmd_rows[self._n + j] = 0.0

    def _update_status(self, j: int) -> None:
        if self._status[j] != DELIVERED:
            enough = len(self._holders[j]) >= self._obj_n[j]
            self._status[j] = CARRIED if enough else AT_ORIGIN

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
        if self._n <= _SCALAR_ROBOTS:
            speeds = spd.tolist()
            # Speeds are >= 0 or NaN, so a finite sum proves them all finite; only a sum that
            # overflowed needs the one-by-one look. max() below would miss a NaN not in front.
            if not math.isfinite(sum(speeds)) and not all(map(math.isfinite, speeds)):
                raise ValueError("desired_velocities must be finite")
            top = max(speeds)
        else:
            top = float(spd.max())
            if not math.isfinite(top):
                raise ValueError("desired_velocities must be finite")
        rob_cmd = self._cmd_rows[: self._n]
        rob_cmd[:] = v
        if top > p.speed:
            self._clip(spd)
        self._delivered_now.clear()
        if self._n_holding:
            if not self._plan_ok:
                self._make_plan()
            if len(self._pairs) <= _SCALAR_HOLDERS:
                self._command_carriers_scalar()
            else:
                self._command_carriers_array()
        elif self._moving_ids:
            self._set_moving([])
        pmb.set_space_bodies(self.space, pmb.BodyFields.VELOCITY, self._cmd_buf)
        sub = p.substep_dt
        for _ in range(p.substeps):
            self.space.step(sub)
        self._read_state()
        # Only a moving object can arrive, and only a held one moves.
        if self._moving_ids:
            self._check_deliveries()

    def _clip(self, spd: NDArray[np.float64]) -> None:
        speed, cmd = self.params.speed, self._cmd
        fast = np.flatnonzero(spd > speed)
        if len(fast) <= _SCALAR_ROBOTS:
            # Navigation leaves a few speeds a rounding above the top: scale those one by one.
            for i in fast.tolist():
                f = speed / spd.item(i)
                cmd[2 * i], cmd[2 * i + 1] = cmd.item(2 * i) * f, cmd.item(2 * i + 1) * f
        else:
            rob_cmd = self._cmd_rows[: self._n]
            rob_cmd[fast] *= (speed / spd[fast])[:, None]

    def _make_plan(self) -> None:
        n = self._n
        carried = np.flatnonzero(self._status == CARRIED)
        holders = np.flatnonzero(self._held >= 0)
        objs = self._held[holders].astype(np.intp)
        off = self._offset[holders]
        dst = self._obj_dst[carried]
        nc, nh = len(carried), len(holders)
        c, h = carried.tolist(), holders.tolist()
        self._carried_plan = list(
            zip([2 * (n + j) for j in c], c, dst[:, 0].tolist(), dst[:, 1].tolist(),
                range(0, 2 * nc, 2), strict=True)
        )  # fmt: skip
        self._pairs = list(
            zip([2 * i for i in h], objs.tolist(), off[:, 0].tolist(), off[:, 1].tolist(),
                range(2 * nc, 2 * (nc + nh), 2), range(2 * (nc + nh), 2 * (nc + 2 * nh), 2),
                strict=True)
        )  # fmt: skip
        # State-table index of the x of each body the carrying reads: carried objects, then
        # holders, then the objects they hold; y follows its x.
        px = 4 * np.concatenate([n + carried, holders, n + objs])
        self._plan_x, self._plan_y = px, px + 1
        self._plan_xy = np.stack([px, px + 1], axis=1).ravel()
        self._carried_idx = carried
        self._carried_dst_x, self._carried_dst_y = dst[:, 0].copy(), dst[:, 1].copy()
        self._holder_off_x, self._holder_off_y = off[:, 0].copy(), off[:, 1].copy()
        # Command-buffer index of the x of carried objects, holders and the holders' objects.
        self._cmd_carried_x, self._cmd_holder_x = 2 * (n + carried), 2 * holders
        self._cmd_held_x = 2 * (n + objs)
        self._plan_ok = True

    def _set_moving(self, ids: list[int]) -> None:
        if ids != self._moving_ids:
            mv = self._moving
            for j in self._moving_ids:
                mv[j] = False
            for j in ids:
                mv[j] = True
            self._moving_ids = ids

    def _command_carriers_scalar(self) -> None:
        # The same float64 operations, in the same order, as _command_carriers_array, so both
        # give bit-identical commands; Python floats only skip numpy's per-call overhead. The
        # state table holds exactly the positions that _read_state copied out.
        p = self.params
        dt, cmd = p.dt, self._cmd
        xy: list[float] = self._state[self._plan_xy].tolist()
        obj_vel: dict[int, tuple[float, float]] = {}
        moving: list[int] = []
        carried = self._carried_plan
        if carried:
            dxs = [tx - xy[s] for _, _, tx, _, s in carried]
            dys = [ty - xy[s + 1] for _, _, _, ty, s in carried]
            # libm's hypot, as the array path uses: math.hypot differs in the last bit at times.
            dists: list[float] = np.hypot(dxs, dys).tolist()
            reach = p.carry_speed * dt
            for (c, j, _, _, _), dx, dy, dist in zip(carried, dxs, dys, dists, strict=True):
                # Shorten the last stride to land on the destination: never overshoot it.
                stride = dist if dist < reach else reach
                scale = stride / (dist * dt) if dist > 0 else 0.0
                vx, vy = dx * scale, dy * scale
                cmd[c], cmd[c + 1] = vx, vy
                obj_vel[j] = (vx, vy)
                if vx != 0.0 or vy != 0.0:
                    moving.append(j)
        speed = p.speed
        top2 = speed * speed
        rest = (0.0, 0.0)
        for c, j, ox, oy, a, b in self._pairs:
            # Ride with the object, plus whatever closes the gap to the grasp offset in one
            # tick, capped at top speed so a blocked holder cannot be flung.
            cx = (xy[b] + ox - xy[a]) / dt
            cy = (xy[b + 1] + oy - xy[a + 1]) / dt
            c2 = cx * cx + cy * cy
            if c2 > top2:
                f = speed / math.sqrt(c2)
                cx, cy = cx * f, cy * f
            vx, vy = obj_vel.get(j, rest)
            cmd[c], cmd[c + 1] = vx + cx, vy + cy
        self._set_moving(moving)

    def _command_carriers_array(self) -> None:
        # Coordinates travel as separate x and y vectors gathered by flat index: numpy's 2-D
        # fancy indexing and its short-axis reductions cost several times more.
        p = self.params
        n, cmd, dt = self._n, self._cmd, p.dt
        xs, ys = self._state.take(self._plan_x), self._state.take(self._plan_y)
        carried = self._carried_idx
        nc, nh = len(carried), len(self._pairs)
        cmd[2 * n : 2 * (n + self._m)] = 0.0
        moving = carried
        if nc:
            dx, dy = self._carried_dst_x - xs[:nc], self._carried_dst_y - ys[:nc]
            dist = np.hypot(dx, dy)
            # Shorten the last stride to land on the destination: never overshoot it.
            stride = np.minimum(p.carry_speed * dt, dist)
            scale = np.zeros(nc, dtype=np.float64)
            np.divide(stride, dist * dt, out=scale, where=dist > 0)
            vx, vy = dx * scale, dy * scale
            cx_idx = self._cmd_carried_x
            cmd[cx_idx], cmd[cx_idx + 1] = vx, vy
            moving = carried[(vx != 0.0) | (vy != 0.0)]
        # Ride with the object, plus whatever closes the gap to the grasp offset in one tick,
        # capped at top speed so a blocked holder cannot be flung.
        cx = (xs[nc + nh :] + self._holder_off_x - xs[nc : nc + nh]) / dt
        cy = (ys[nc + nh :] + self._holder_off_y - ys[nc : nc + nh]) / dt
        c2 = cx * cx + cy * cy
        big = c2 > p.speed * p.speed
        if big.any():
            f = p.speed / np.sqrt(c2[big])
            cx[big] *= f
            cy[big] *= f
        hx, ox = self._cmd_holder_x, self._cmd_held_x
        cmd[hx] = cmd.take(ox) + cx
        cmd[hx + 1] = cmd.take(ox + 1) + cy
        self._moving[:] = False
        self._moving[moving] = True
        self._moving_ids = moving.tolist()

    def _read_state(self) -> None:
        self._state_buf.clear()
        pmb.get_space_bodies(self.space, _STATE_FIELDS, self._state_buf)
        np.copyto(self._rob_pos, self._st_rob_pos)
        np.copyto(self._rob_vel, self._st_rob_vel)
        if self._n_holding:
            # Objects move only while held, so their rows are stale-proof otherwise.
            np.copyto(self._obj_pos, self._st_obj_pos)

    def _check_deliveries(self) -> None:
        ids = self._moving_ids
        pos, dst = self._obj_pos, self._obj_dst
        tol = self.params.delivery_tolerance
        done: list[int]
        if len(ids) <= _SCALAR_HOLDERS:
            lo, hi = self._tol2_band
            done = []
            for j in ids:
                dx, dy = dst.item(j, 0) - pos.item(j, 0), dst.item(j, 1) - pos.item(j, 1)
                d2 = dx * dx + dy * dy
                # Outside a thin band around the tolerance the squared distance decides as
                # hypot would; inside it hypot itself decides, so the outcome is hypot's.
                if d2 <= lo or (d2 < hi and float(np.hypot(dx, dy)) <= tol):
                    done.append(j)
        else:
            fx = 2 * np.array(ids, dtype=np.intp)
            pf, df = pos.reshape(-1), dst.reshape(-1)
            dist = np.hypot(df.take(fx) - pf.take(fx), df.take(fx + 1) - pf.take(fx + 1))
            done = [j for j, ok in zip(ids, (dist <= tol).tolist(), strict=True) if ok]
        for j in done:
            self._status[j] = DELIVERED
            self._obj_shapes[j].filter = _NO_COLLISION
            self._cmd_rows[self._n + j] = 0.0
            self._delivered_now.append(j)
        if done:
            self._plan_ok = False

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
