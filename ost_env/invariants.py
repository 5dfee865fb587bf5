"""The world's invariants, checked on every tick from the pymunk bodies, not from bookkeeping.

:func:`watch` wraps one World's ``step`` so that an :class:`InvariantCheck` measures, after every
tick, from the positions of the pymunk bodies themselves (read from the space, not from the
World's buffers):

- ``nan``: every body's position is finite;
- ``outside``: every disc lies inside the area, up to one substep's travel at top speed;
- ``resting_moved``: an object that rested during the tick (held by fewer than n_i robots) did
  not move at all, not even by a rounding;
- ``delivered_moved``: a delivered object moved at most :data:`SETTLE` in the tick, and
  ``delivered_away``: it lies within ``delivery_tolerance`` of its destination;
- ``holders``: holder sets are disjoint and agree with what each robot holds, and an object is
  CARRIED exactly when at least n_i robots hold it;
- ``grip``: each holder stays within ``grip_tolerance`` of its place on the object (its offset
  to the object's centre as measured on the tick it grasped), and within grasp reach of the
  object's rim (``grasp_margin`` plus the grip tolerance);
- ``robot_robot``, ``robot_object``, ``object_object``: no two colliding discs overlap by more
  than ``impact_overlap`` (a delivered object collides with nothing; a holder and the object it
  holds are one body);
- ``free_speed``: a robot holding nothing moved at most ``speed * dt`` (share of it, up to
  ``1 + speed_tolerance``); ``carry_speed``: a carried object and its holders at most
  ``carry_speed * dt`` (up to ``1 + carry_speed_tolerance``); ``pinned``: a holder of a resting
  object at most ``grip_tolerance``.

Who holds what is read from the World (``robot_holding``, ``holders``, ``object_status``): that
is what the checks hold the bodies to; every distance is measured. Each kind keeps its worst
value, where it happened and the number of ticks on which it exceeded its tolerance. The
tolerances are the World's own (:class:`ost_env.world.params.PhysicsParams`).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ost_env.world.physics import AT_ORIGIN, CARRIED, DELIVERED, World

__all__ = ["KINDS", "SETTLE", "InvariantCheck", "Worst", "run_checked", "watch"]

SETTLE = 1e-3
"""Metres a delivered object may still move in one tick: it is a dynamic body that has just lost
its holders' joints, and the solver may leave a residue (1e-5 m seen), never more than this."""

KINDS = (
    "nan",
    "outside",
    "resting_moved",
    "delivered_moved",
    "delivered_away",
    "holders",
    "grip",
    "robot_robot",
    "robot_object",
    "object_object",
    "free_speed",
    "carry_speed",
    "pinned",
)
"""Every kind of invariant checked, in report order."""


@dataclass
class Worst:
    """The largest value seen of one measured quantity (once per tick), and where."""

    tolerance: float = 0.0
    value: float = 0.0
    where: tuple[object, ...] = ()
    count: int = 0  # ticks over the tolerance
    seen: int = 0  # ticks measured

    def see(self, value: float, where: tuple[object, ...]) -> None:
        self.seen += 1
        # NaN compares false with everything: count it as over the tolerance.
        if not value <= self.tolerance:
            self.count += 1
        if value > self.value or (value != value and self.value == self.value):
            self.value, self.where = value, where


@dataclass
class InvariantCheck:
    """Call :meth:`before_step` before and :meth:`after_step` after each ``World.step``
    (:func:`watch` does both)."""

    world: World
    tick: int = 0
    kinds: dict[str, Worst] = field(default_factory=dict)

    def __post_init__(self) -> None:
        w, p = self.world, self.world.params
        # The World's stated tolerances: metres, or a share of top speed above 1.
        tol = {
            "grip": p.grip_tolerance,
            "robot_robot": p.impact_overlap,
            "robot_object": p.impact_overlap,
            "object_object": p.impact_overlap,
            "free_speed": 1.0 + p.speed_tolerance,
            "carry_speed": 1.0 + p.carry_speed_tolerance,
            "pinned": p.grip_tolerance,
            "outside": p.step_length / p.substeps,
            "delivered_moved": SETTLE,
        }
        self.kinds = {k: Worst(tolerance=tol.get(k, 0.0)) for k in KINDS}
        robots = sorted(w.shape_robot.items(), key=lambda item: item[1])
        objects = sorted(w.shape_object.items(), key=lambda item: item[1])
        bodies = [s.body for s, _ in robots] + [s.body for s, _ in objects]
        self._bodies = [b for b in bodies if b is not None]
        if len(self._bodies) != w.n_robots + w.n_objects:
            raise ValueError("every robot and object shape of the World must have a body")
        self._n, self._m = w.n_robots, w.n_objects
        self._offsets: dict[int, tuple[int, NDArray[np.float64]]] = {}
        self._before = self._read()
        self._held = np.array(w.robot_holding, dtype=np.int64)
        self._status = np.array(w.object_status)

    def __getattr__(self, name: str) -> Worst:
        # check.grip, check.robot_robot, ...: the kinds by name.
        kinds = self.__dict__.get("kinds", {})
        if name in kinds:
            return kinds[name]
        raise AttributeError(name)

    def _read(self) -> NDArray[np.float64]:
        """(N + M, 2) body positions, straight from pymunk: robots, then objects."""
        return np.array([tuple(b.position) for b in self._bodies], dtype=np.float64).reshape(-1, 2)

    def before_step(self) -> None:
        """Record who holds what for this tick, and the grasp offsets of robots that grasped
        since the last step (from the body positions)."""
        w, n = self.world, self._n
        pos = self._read()
        held = np.array(w.robot_holding, dtype=np.int64)
        for i, j in enumerate(held.tolist()):
            known = self._offsets.get(i)
            if j < 0:
                self._offsets.pop(i, None)
            elif known is None or known[0] != j:
                self._offsets[i] = (j, pos[i] - pos[n + j])
        self._before, self._held, self._status = pos, held, np.array(w.object_status)

    def after_step(self) -> None:
        """Measure every kind on the tick just stepped."""
        self.tick += 1
        t, w, p = self.tick, self.world, self.world.params
        n = self._n
        k = self.kinds
        pos = self._read()
        rob, obj = pos[:n], pos[n:]
        held, status_before = self._held, self._status
        status = np.array(w.object_status)
        finite = bool(np.isfinite(pos).all())
        k["nan"].see(0.0 if finite else 1.0, (t,))
        if not finite:
            return  # every distance below would be NaN
        rr, orad = p.robot_radius, np.array(w.object_radii)
        k["outside"].see(_outside(rob, obj, rr, orad, p.area_width, p.area_height), (t,))
        step = np.hypot(*(pos - self._before).T)
        step_r, step_o = step[:n], step[n:]
        carried = status_before == CARRIED
        _see_max(k["resting_moved"], step_o, status_before == AT_ORIGIN, t, "object")
        _see_max(k["delivered_moved"], step_o, status_before == DELIVERED, t, "object")
        away = np.hypot(*(obj - np.array(w.object_destinations)).T) - p.delivery_tolerance
        _see_max(k["delivered_away"], away, status == DELIVERED, t, "object")
        k["holders"].see(float(_holder_errors(w, status)), (t,))
        self._grip(rob, obj, rr, orad, t)
        self._overlaps(rob, obj, rr, orad, status, held, t)
        free = held < 0
        holder_carried = np.zeros(n, dtype=bool)
        holder_carried[~free] = carried[held[~free]]
        _see_max(k["free_speed"], step_r / (p.speed * p.dt), free, t, "robot")
        share = np.concatenate((step_r, step_o)) / (p.carry_speed * p.dt)
        _see_max(k["carry_speed"], share, np.concatenate((holder_carried, carried)), t, "body")
        _see_max(k["pinned"], step_r, ~free & ~holder_carried, t, "robot")
        self._before = pos

    def _grip(
        self,
        rob: NDArray[np.float64],
        obj: NDArray[np.float64],
        rr: float,
        orad: NDArray[np.float64],
        t: int,
    ) -> None:
        worst, where = 0.0, (t, -1, -1)
        reach = self.world.params.grasp_margin
        for i, (j, off) in self._offsets.items():
            d = rob[i] - obj[j]
            err = float(np.hypot(*(d - off)))
            # Within grasp reach of the rim too: the offset measured at the grasp was.
            rim = float(np.hypot(*d)) - rr - float(orad[j]) - reach
            err = max(err, rim)
            if err > worst:
                worst, where = err, (t, i, j)
        if self._offsets:
            self.kinds["grip"].see(worst, where)

    def _overlaps(
        self,
        rob: NDArray[np.float64],
        obj: NDArray[np.float64],
        rr: float,
        orad: NDArray[np.float64],
        status: NDArray[np.int8],
        held: NDArray[np.int64],
        t: int,
    ) -> None:
        n, m, k = self._n, self._m, self.kinds
        live = status != DELIVERED
        if n > 1:
            over = 2 * rr - _pairwise(rob, rob)
            np.fill_diagonal(over, -np.inf)
            _see_argmax(k["robot_robot"], over, t)
        if m:
            over = rr + orad[None, :] - _pairwise(rob, obj)
            over[:, ~live] = -np.inf
            mine = np.flatnonzero(held >= 0)
            over[mine, held[mine]] = -np.inf
            _see_argmax(k["robot_object"], over, t)
        if m > 1:
            over = orad[:, None] + orad[None, :] - _pairwise(obj, obj)
            np.fill_diagonal(over, -np.inf)
            over[~live, :] = -np.inf
            over[:, ~live] = -np.inf
            _see_argmax(k["object_object"], over, t)

    def violations(self) -> list[str]:
        """One line per kind that exceeded its tolerance on some tick."""
        return [
            f"{name}: worst {v.value:.4g} (tolerance {v.tolerance:.4g}) at {v.where}, "
            f"{v.count} ticks over tolerance"
            for name, v in self.kinds.items()
            if v.count
        ]

    def counts(self) -> dict[str, int]:
        """Ticks over tolerance, per kind."""
        return {name: v.count for name, v in self.kinds.items()}

    def summary(self) -> dict[str, tuple[float, tuple[object, ...], int]]:
        """The worst value, where, and how many ticks exceeded the tolerance, per kind."""
        return {name: (v.value, v.where, v.count) for name, v in self.kinds.items()}


def _pairwise(a: NDArray[np.float64], b: NDArray[np.float64]) -> NDArray[np.float64]:
    d = a[:, None, :] - b[None, :, :]
    return np.asarray(np.hypot(d[..., 0], d[..., 1]))


def _see_argmax(worst: Worst, over: NDArray[np.float64], t: int) -> None:
    a, b = np.unravel_index(int(np.argmax(over)), over.shape)
    value = float(over[a, b])
    worst.see(max(value, 0.0), (t, int(a), int(b)))


def _see_max(worst: Worst, values: NDArray[np.float64], mask: Any, t: int, what: str) -> None:
    """The tick's largest of ``values`` where ``mask`` holds (nothing measured if none)."""
    idx = np.flatnonzero(mask)
    if len(idx):
        i = int(idx[np.argmax(values[idx])])
        worst.see(max(float(values[i]), 0.0), (t, what, i))


def _holder_errors(w: World, status: NDArray[np.int8]) -> int:
    """How many holder bookkeeping rules fail: sets not disjoint, robot_holding disagreeing,
    a status other than the three, CARRIED without n_i holders or AT_ORIGIN with them."""
    held = w.robot_holding.tolist()
    need = w.object_n.tolist()
    errors, seen = 0, set[int]()
    for j in range(w.n_objects):
        holders = w.holders(j)
        errors += len(seen & holders)
        seen |= holders
        errors += sum(held[i] != j for i in holders)
        s = int(status[j])
        if s not in (AT_ORIGIN, CARRIED, DELIVERED) or (
            s != DELIVERED and (s == CARRIED) != (len(holders) >= need[j])
        ):
            errors += 1
    errors += sum(j >= 0 for j in held) - len(seen)
    return errors


def _outside(
    rob: NDArray[np.float64],
    obj: NDArray[np.float64],
    rr: float,
    orad: NDArray[np.float64],
    width: float,
    height: float,
) -> float:
    """How far the disc that sticks out furthest lies beyond the area's edge (0 if none)."""
    worst = 0.0
    for pos, r in ((rob, np.full(len(rob), rr)), (obj, orad)):
        if len(pos):
            worst = max(worst, float((r - pos[:, 0]).max()), float((r - pos[:, 1]).max()))
            worst = max(worst, float((pos[:, 0] + r - width).max()))
            worst = max(worst, float((pos[:, 1] + r - height).max()))
    return worst


def watch(world: World) -> InvariantCheck:
    """Wrap ``world.step`` (on this instance only) so that every step is checked."""
    check = InvariantCheck(world)
    step = world.step

    def checked_step(v: NDArray[np.float64]) -> None:
        check.before_step()
        step(v)
        check.after_step()

    world.step = checked_step  # type: ignore[method-assign,assignment]
    return check


def run_checked(env: Any, seed: int) -> tuple[dict[str, Any], InvariantCheck]:
    """One whole episode of a parallel ``env`` (all actions 0) with every world tick checked;
    its record (``env.episode_record()``) and the check."""
    env.reset(seed=seed)
    check = watch(env.world)
    while env.agents:
        env.step({a: 0 for a in env.agents})
    record: dict[str, Any] = env.episode_record()
    return record, check
