"""Carrying: the velocities that move held objects and their holders, and the delivery check.

An object held by at least its ``n_required`` robots moves straight to its destination at
``carry_speed``; its holders ride along at the offset where they grasped it. Within
``delivery_tolerance`` of the destination it is delivered: it stops and stops colliding.

:class:`Carrying` works on buffers that :class:`ost_env.world.physics.World` owns and lends it
(the command and state tables, the per-object status and per-robot grasp arrays), in place. Who
holds and carries what changes only on grasp, release and delivery, so it keeps a digest of that
(the carry plan) until the World calls :meth:`Carrying.invalidate`. With few holders it does the
arithmetic on Python floats: at small N numpy's per-call overhead, not arithmetic, is the cost.
Either path performs the same float64 operations in the same order.
"""

from __future__ import annotations

import math

import numpy as np
import pymunk
from numpy.typing import NDArray

from ost_env.world.params import PhysicsParams

__all__ = ["AT_ORIGIN", "CARRIED", "DELIVERED", "Carrying"]

AT_ORIGIN = 0
"""Resting, not delivered: at its origin unless it was carried and then let go part-way."""
CARRIED = 1
"""Held by at least ``n_required`` robots, so it moves toward its destination."""
DELIVERED = 2
"""Within tolerance of its destination; immobile and collides with nothing."""

_NO_COLLISION = pymunk.ShapeFilter(categories=0, mask=0)
# Up to this many holders the carrying arithmetic runs on Python floats (about 1 us per holder);
# beyond it the array path wins, whose ~30 numpy calls cost ~50 us whatever the count.
_SCALAR_HOLDERS = 24


class Carrying:
    """The carry plan, the carriers' commands and the delivery check of one World.

    Every array passed in is the World's own buffer, read and written in place, never replaced:
    ``cmd`` the flat native-order command table (robots, objects, static body), ``state`` the
    flat position/velocity table of the last read, ``status`` and ``moving`` per object,
    ``held`` and ``offset`` per robot. ``delivered`` is the World's list of this step's
    deliveries, which it clears and this appends to.
    """

    def __init__(
        self,
        params: PhysicsParams,
        cmd: NDArray[np.float64],
        state: NDArray[np.float64],
        obj_pos: NDArray[np.float64],
        obj_dst: NDArray[np.float64],
        status: NDArray[np.int8],
        moving: NDArray[np.bool_],
        held: NDArray[np.int64],
        offset: NDArray[np.float64],
        obj_shapes: list[pymunk.Circle],
        delivered: list[int],
    ) -> None:
        self.params = params
        self._n, self._m = len(held), len(status)
        self._cmd, self._state = cmd, state
        self._cmd_rows = cmd.reshape(-1, 2)
        self._obj_pos, self._obj_dst = obj_pos, obj_dst
        self._status, self._moving = status, moving
        self._held, self._offset = held, offset
        self._obj_shapes = obj_shapes
        self._delivered = delivered
        # Objects commanded to move this step: only they can arrive, and the World asks.
        self.moving_ids: list[int] = []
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
        # Rounding leaves the squared distance and hypot within ~1e-16 of exact, so outside a
        # 1e-9 band around tol**2 the square decides as hypot would. Near float's range limits
        # that no longer holds, and hypot decides every case.
        tol = params.delivery_tolerance
        band = (tol * tol * (1.0 - 1e-9), tol * tol * (1.0 + 1e-9))
        self._tol2_band = band if 1e-100 < tol < 1e100 else (-1.0, math.inf)

    def invalidate(self) -> None:
        """Forget the carry plan: call on every grasp and release."""
        self._plan_ok = False

    def command(self) -> None:
        """Write the commands of carried objects and of every holder; at least one robot holds."""
        if not self._plan_ok:
            self._make_plan()
        if len(self._pairs) <= _SCALAR_HOLDERS:
            self._command_scalar()
        else:
            self._command_array()

    def stop(self) -> None:
        """Mark no object as moving: nobody holds anything this step."""
        if self.moving_ids:
            self._set_moving([])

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
        if ids != self.moving_ids:
            mv = self._moving
            for j in self.moving_ids:
                mv[j] = False
            for j in ids:
                mv[j] = True
            self.moving_ids = ids

    def _command_scalar(self) -> None:
        # The same float64 operations, in the same order, as _command_array, so both give
        # bit-identical commands; Python floats only skip numpy's per-call overhead. The state
        # table holds exactly the positions that the World's last read copied out.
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

    def _command_array(self) -> None:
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
        self.moving_ids = moving.tolist()

    def check_deliveries(self) -> None:
        """Deliver every moving object now within tolerance of its destination."""
        ids = self.moving_ids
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
            self._delivered.append(j)
        if done:
            self._plan_ok = False
