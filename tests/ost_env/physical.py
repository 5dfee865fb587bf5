"""A per-tick physical check of a World, measured from positions, not read from bookkeeping.

After every step :class:`PhysicalCheck` measures, from the robot and object positions alone:

- grip: each holder's offset to the object it holds, against the offset measured (from
  positions) on the tick it grasped;
- overlaps between every robot pair, robot and object, and object pair that collide (delivered
  objects collide with nothing; a holder and the object it holds are one body);
- displacement in the tick: a free robot at most ``speed * dt`` (up to ``speed_tolerance``), a
  carried object and its holders at most ``carry_speed * dt`` (up to ``carry_speed_tolerance``),
  a holder of a resting object at most ``grip_tolerance``, an object that is not carried not at
  all;
- that every disc lies inside the area (up to one substep's travel at top speed).

Tolerances are the World's own (``PhysicsParams.grip_tolerance``, ``impact_overlap``,
``speed_tolerance``, ``carry_speed_tolerance``).

Who holds what comes from ``World.robot_holding`` (what the robot is doing); every distance is
measured. The worst value of each kind, with the tick and bodies where it happened, is kept.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ost_env.world import CARRIED, DELIVERED, World


@dataclass
class Worst:
    """The largest value seen of one measured quantity, and where."""

    value: float = 0.0
    where: tuple[object, ...] = ()
    count: int = 0  # measurements over the tolerance
    seen: int = 0  # measurements

    def see(self, value: float, where: tuple[object, ...], tol: float) -> None:
        self.seen += 1
        if value > tol:
            self.count += 1
        if value > self.value:
            self.value, self.where = value, where


@dataclass
class PhysicalCheck:
    """Call :meth:`before_step` before and :meth:`after_step` after each ``World.step``."""

    world: World
    tick: int = 0
    grip: Worst = field(default_factory=Worst)
    robot_robot: Worst = field(default_factory=Worst)
    robot_object: Worst = field(default_factory=Worst)
    object_object: Worst = field(default_factory=Worst)
    free_speed: Worst = field(default_factory=Worst)  # displacement / (speed * dt)
    carry_speed: Worst = field(default_factory=Worst)  # displacement / (carry_speed * dt)
    pinned: Worst = field(default_factory=Worst)  # displacement of holders of resting objects
    resting: Worst = field(default_factory=Worst)  # displacement of objects not carried
    outside: Worst = field(default_factory=Worst)

    def __post_init__(self) -> None:
        p = self.world.params
        # The World's stated tolerances (PhysicsParams): metres, or a share of top speed.
        self.tol_grip = p.grip_tolerance
        self.tol_overlap = p.impact_overlap
        self.tol_speed = p.speed_tolerance
        self.tol_carry_speed = p.carry_speed_tolerance
        self.tol_outside = p.step_length / p.substeps
        self._offsets: dict[int, tuple[int, np.ndarray]] = {}
        self._snapshot()

    def _snapshot(self) -> None:
        w = self.world
        self._rob = w.robot_positions.copy()
        self._obj = w.object_positions.copy()

    def before_step(self) -> None:
        """Record the grasp offsets of robots that grasped since the last step, from positions."""
        w = self.world
        held = w.robot_holding.tolist()
        for i, j in enumerate(held):
            known = self._offsets.get(i)
            if j < 0:
                self._offsets.pop(i, None)
            elif known is None or known[0] != j:
                self._offsets[i] = (j, w.robot_positions[i] - w.object_positions[j])
        self._rob = w.robot_positions.copy()
        self._obj = w.object_positions.copy()
        self._status = w.object_status.copy()
        self._held = np.array(held, dtype=np.int64)

    def after_step(self) -> None:
        w, p = self.world, self.world.params
        self.tick += 1
        t = self.tick
        rob, obj = w.robot_positions, w.object_positions
        rr, orad = p.robot_radius, w.object_radii
        held = self._held
        status = self._status
        live = status != DELIVERED
        for i, (j, off) in self._offsets.items():
            err = float(np.hypot(*(rob[i] - obj[j] - off)))
            self.grip.see(err, (t, i, j), self.tol_grip)
        n, m = w.n_robots, w.n_objects
        if n > 1:
            d = np.hypot(*(rob[:, None] - rob[None]).transpose(2, 0, 1))
            over = 2 * rr - d
            np.fill_diagonal(over, -np.inf)
            a, b = np.unravel_index(int(np.argmax(over)), over.shape)
            self.robot_robot.see(float(over[a, b]), (t, int(a), int(b)), self.tol_overlap)
        if m:
            d = np.hypot(*(rob[:, None] - obj[None]).transpose(2, 0, 1))
            over = rr + orad[None, :] - d
            over[:, ~live] = -np.inf
            mine = held >= 0
            over[np.flatnonzero(mine), held[mine]] = -np.inf
            a, b = np.unravel_index(int(np.argmax(over)), over.shape)
            self.robot_object.see(float(over[a, b]), (t, int(a), int(b)), self.tol_overlap)
        if m > 1:
            d = np.hypot(*(obj[:, None] - obj[None]).transpose(2, 0, 1))
            over = orad[:, None] + orad[None, :] - d
            np.fill_diagonal(over, -np.inf)
            over[~live, :] = -np.inf
            over[:, ~live] = -np.inf
            a, b = np.unravel_index(int(np.argmax(over)), over.shape)
            self.object_object.see(float(over[a, b]), (t, int(a), int(b)), self.tol_overlap)
        step_r = np.hypot(*(rob - self._rob).T)
        step_o = np.hypot(*(obj - self._obj).T) if m else np.zeros(0)
        carried = status == CARRIED
        for i in range(n):
            j = int(held[i])
            if j < 0:
                self.free_speed.see(
                    step_r[i] / (p.speed * p.dt), (t, "robot", i), 1 + self.tol_speed
                )
            elif carried[j]:
                share = step_r[i] / (p.carry_speed * p.dt)
                self.carry_speed.see(share, (t, "holder", i), 1 + self.tol_carry_speed)
            else:
                # Pinned to a resting object: it may be jostled, by up to the grip tolerance.
                self.pinned.see(step_r[i], (t, "holder", i), self.tol_grip)
        for j in range(m):
            if carried[j]:
                share = step_o[j] / (p.carry_speed * p.dt)
                self.carry_speed.see(share, (t, "object", j), 1 + self.tol_carry_speed)
            else:
                # Nothing moves an object that is not carried, not even by a rounding.
                self.resting.see(step_o[j], (t, "object", j), 0.0)
        self.outside.see(_outside(w), (t,), self.tol_outside)

    def violations(self) -> list[str]:
        """One line per measured quantity that exceeded its tolerance on some tick."""
        return [f"{k}: worst {v:.4g} at {where}, {c} ticks over tolerance"
                for k, (v, where, c) in self.summary().items() if c]  # fmt: skip

    def summary(self) -> dict[str, tuple[float, tuple[object, ...], int]]:
        """The worst value, where, and how many ticks exceeded the tolerance, per quantity."""
        names = ("grip", "robot_robot", "robot_object", "object_object", "free_speed",
                 "carry_speed", "pinned", "resting", "outside")  # fmt: skip
        return {k: (getattr(self, k).value, getattr(self, k).where, getattr(self, k).count)
                for k in names}  # fmt: skip


def _outside(w: World) -> float:
    """How far the disc that sticks out furthest lies beyond the area's edge (0 if none)."""
    p = w.params
    worst = 0.0
    for pos, r in ((w.robot_positions, np.full(w.n_robots, p.robot_radius)),
                   (w.object_positions, w.object_radii)):  # fmt: skip
        if len(pos):
            worst = max(worst, float((r - pos[:, 0]).max()), float((r - pos[:, 1]).max()))
            worst = max(worst, float((pos[:, 0] + r - p.area_width).max()))
            worst = max(worst, float((pos[:, 1] + r - p.area_height).max()))
    return worst


def watch(world: World) -> PhysicalCheck:
    """Wrap ``world.step`` (on this instance only) so that every step is checked."""
    check = PhysicalCheck(world)
    step = world.step

    def checked_step(v: np.ndarray) -> None:
        check.before_step()
        step(v)
        check.after_step()

    world.step = checked_step  # type: ignore[method-assign]
    return check


def run_checked(env: object, seed: int) -> tuple[dict[str, object], PhysicalCheck]:
    """One whole episode of ``env`` (all actions 0) with every world step checked."""
    env.reset(seed=seed)  # type: ignore[attr-defined]
    check = watch(env.world)  # type: ignore[attr-defined]
    while env.agents:  # type: ignore[attr-defined]
        env.step({a: 0 for a in env.agents})  # type: ignore[attr-defined]
    return env.episode_record(), check  # type: ignore[attr-defined]
