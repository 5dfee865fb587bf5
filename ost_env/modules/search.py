"""The search module: covers the robot's own subarea cell by cell and recognises objects.

Each robot's subarea is cut into the same grid of cells (:mod:`ost_env.world.cells`), each small
enough that a robot within :data:`REACHED` of its centre senses all of it. A cell of robot r is
*covered* once r, while its behaviour is SWEEP, has been at a point from which every point of
the cell is within the sensing radius; only r's own cells count for r, whoever else passes by.
C-subarea-searched (:meth:`SearchModule.finished`) holds once all of them are covered, so a
robot that finishes has had every point of its subarea in sensing range while it was searching.

The sweep is a sequence of cell choices. A sweeping robot heads for the centre of its *target*
cell; it needs a new target when it has none, has reached it (within :data:`REACHED`), the target
got covered, or it has made no headway towards it for :data:`STUCK_SECONDS` while sweeping (a
resting object or a standing robot may sit on the cell's centre). The scripted choice
(:meth:`SearchModule.scripted_target`) is the paper's exhaustive sweep: the first uncovered cell
in boustrophedon order, so that after any detour the robot goes back to where it left its lane;
cells it got stuck on come last (fewest times stuck first), so a blocked cell is retried once the
rest is done. A learned search module calls :meth:`SearchModule.set_target` instead.

Points of each robot (all (N, 2) float64, read by the motion module):

- ``goal``: the centre of the current target cell (``home`` before the first choice and once the
  subarea is covered);
- ``resume``: where the sweep stopped, the robot's position on its last sweeping tick (``home``
  before it has swept), to which RETURNING goes back;
- ``home``: :func:`ost_env.world.layout.home_point`, where the robot starts and where it waits
  (SUB-FIN, IDLE) once done.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
from numpy.typing import NDArray

from ost_env.capabilities.sensing import Neighbours
from ost_env.world.cells import MAX_CELLS, REACHED, CellGrid, cell_grid, cell_shape
from ost_env.world.layout import home_point
from ost_env.world.params import PhysicsParams
from ost_env.world.physics import AT_ORIGIN, World

__all__ = ["REACHED", "STUCK_PROGRESS", "STUCK_SECONDS", "SearchModule"]

STUCK_SECONDS = 5.0
"""Sweeping time without getting :data:`STUCK_PROGRESS` closer to the target that makes a robot
give that target up for now (s); a free robot at top speed gains that much in a tick or two."""
STUCK_PROGRESS = 0.1
"""Headway towards the target that counts as progress (m)."""


def grid_shape(params: PhysicsParams, rects: NDArray[np.float64]) -> tuple[int, int]:
    """(rows, cols) of every subarea's cell grid."""
    rects = np.asarray(rects, dtype=np.float64)
    # partition() makes equal rects up to the last ulp of their shared edges: the largest
    # extents give one shape whose cells fit the bound in every rect.
    width = float((rects[:, 2] - rects[:, 0]).max())
    height = float((rects[:, 3] - rects[:, 1]).max())
    return cell_shape(width, height, float(params.sensing_radius), REACHED)


class SearchModule:
    """Per robot: its coverage grid, which cells are covered, its target and its sweep points."""

    def __init__(self, params: PhysicsParams, rects: NDArray[np.float64]) -> None:
        rects = np.asarray(rects, dtype=np.float64)
        if rects.ndim != 2 or rects.shape[1] != 4 or len(rects) < 1:
            raise ValueError(f"rects must have shape (N, 4) with N >= 1, got {rects.shape}")
        n = len(rects)
        self.params = params
        self.radius = float(params.sensing_radius)
        rows, cols = grid_shape(params, rects)
        if n * rows * cols > MAX_CELLS:
            raise ValueError(
                f"{n} subareas of {rows} x {cols} cells are {n * rows * cols} cells, more than "
                f"{MAX_CELLS}: the area is too large for sensing_radius {self.radius!r}"
            )
        self.grids: list[CellGrid] = [cell_grid(rect, rows, cols) for rect in rects]
        self.cells_per_robot = rows * cols
        self._covered = [bytearray(self.cells_per_robot) for _ in range(n)]
        self._count = [0] * n
        # The scripted choice's state: how far along the order every cell is covered, and how
        # often the robot got stuck on each cell it gave up.
        self._first = [0] * n
        self._stuck_on: list[dict[int, int]] = [{} for _ in range(n)]
        self._target = [-1] * n
        self._best = [math.inf] * n  # closest the robot has come to its target
        self._idle = [0] * n  # sweeping ticks since it last came STUCK_PROGRESS closer
        self._stuck = [False] * n
        self._reached = [False] * n
        self._patience = max(1, math.ceil(STUCK_SECONDS / float(params.dt) - 1e-9))
        self.stuck_events = 0
        """How many times a robot gave up a target for lack of headway (a diagnostic)."""
        self.home = np.array(
            [home_point(rect, params.lane_spacing, params.sweep_margin) for rect in rects],
            dtype=np.float64,
        ).reshape(n, 2)
        self.resume = self.home.copy()
        self.goal = self.home.copy()

    # -- queries ---------------------------------------------------------------------------
    def finished(self, robot: int) -> bool:
        """C-subarea-searched: every cell of ``robot``'s own subarea is covered."""
        return self._count[robot] >= self.cells_per_robot

    def progress(self) -> NDArray[np.float64]:
        """(N,) float64: the fraction of its own cells each robot has covered."""
        return np.array(self._count, dtype=np.float64) / self.cells_per_robot

    def progress_of(self, robot: int) -> float:
        """The fraction of its own cells ``robot`` has covered (an entry of :meth:`progress`)."""
        return self._count[robot] / self.cells_per_robot

    def cell_centres(self, robot: int) -> NDArray[np.float64]:
        """(cells_per_robot, 2) float64: the centres of ``robot``'s cells, by local index."""
        return self.grids[self._robot(robot)].centres()

    def covered_of(self, robot: int) -> NDArray[np.bool_]:
        """(cells_per_robot,) bool: which of ``robot``'s cells are covered (a copy)."""
        return np.frombuffer(bytes(self._covered[self._robot(robot)]), dtype=np.uint8).astype(bool)

    def target(self, robot: int) -> int:
        """The local index of ``robot``'s target cell, or -1 when it has none."""
        return self._target[self._robot(robot)]

    def needs_target(self, robot: int) -> bool:
        """Whether ``robot`` must be given a new target before it can sweep on: it has none, it
        reached or covered it, or it is stuck; never once its subarea is covered."""
        r = self._robot(robot)
        if self._count[r] >= self.cells_per_robot:
            return False
        t = self._target[r]
        return t < 0 or bool(self._covered[r][t]) or self._reached[r] or self._stuck[r]

    def scripted_target(self, robot: int) -> int:
        """The paper's choice: the first uncovered cell in boustrophedon order, among the cells
        ``robot`` got stuck on the fewest times (none, unless something blocked its way)."""
        r = self._robot(robot)
        covered, order = self._covered[r], self.grids[r].order
        if self._count[r] >= self.cells_per_robot:
            raise ValueError(f"robot {r} has covered every cell of its subarea: none is left")
        i = self._first[r]
        while covered[order[i]]:
            i += 1
        self._first[r] = i
        stuck_on = self._stuck_on[r]
        if not stuck_on:
            return order[i]
        best, best_times = -1, math.inf
        for cell in order[i:]:
            if not covered[cell]:
                times = stuck_on.get(cell, 0)
                if times < best_times:
                    best, best_times = cell, times
                    if not times:
                        break
        return best

    # -- commands --------------------------------------------------------------------------
    def set_target(self, robot: int, cell: int) -> None:
        """Make ``cell`` (a local index) ``robot``'s target; ValueError unless it is one of the
        robot's own uncovered cells."""
        r = self._robot(robot)
        if isinstance(cell, bool) or not isinstance(cell, int | np.integer):
            raise ValueError(f"cell must be an int, got {cell!r}")
        k = int(cell)
        if not 0 <= k < self.cells_per_robot:
            raise ValueError(f"cell must be in [0, {self.cells_per_robot}), got {k}")
        if self._covered[r][k]:
            raise ValueError(f"cell {k} of robot {r} is already covered; choose an uncovered one")
        self._target[r] = k
        self.goal[r] = self.grids[r].centre(k)
        self._best[r] = math.inf
        self._idle[r] = 0
        self._stuck[r] = False
        self._reached[r] = False

    def update(self, positions: NDArray[np.float64], sweeping: list[int]) -> None:
        """Mark the cells each robot in ``sweeping`` covers from where it is now, remember that
        point as its resume point, and note whether it reached or is stuck on its target."""
        if not sweeping:
            return
        xy = positions.tolist()
        radius, cells = self.radius, self.cells_per_robot
        for r in sweeping:
            x, y = xy[r]
            covered = self._covered[r]
            for k in self.grids[r].covered_by(x, y, radius):
                if not covered[k]:
                    covered[k] = 1
                    self._count[r] += 1
            self.resume[r] = (x, y)
            if self._count[r] >= cells:
                self._target[r] = -1
                self.goal[r] = self.home[r]
                continue
            t = self._target[r]
            if t < 0 or covered[t]:
                continue
            cx, cy = self.grids[r].centre(t)
            d = math.hypot(x - cx, y - cy)
            self._reached[r] = d <= REACHED
            if d <= self._best[r] - STUCK_PROGRESS:  # always on the first tick (best is inf)
                self._best[r], self._idle[r] = d, 0
            else:
                self._idle[r] += 1
                if self._idle[r] >= self._patience and not self._stuck[r]:
                    self._stuck[r] = True
                    self._stuck_on[r][t] = self._stuck_on[r].get(t, 0) + 1
                    self.stuck_events += 1

    def sweep(self, positions: NDArray[np.float64], sweeping: list[int]) -> None:
        """One tick of the scripted search: :meth:`update`, then a scripted target for every
        sweeping robot that needs one."""
        self.update(positions, sweeping)
        cells, count, target, covered = (
            self.cells_per_robot,
            self._count,
            self._target,
            self._covered,
        )
        for r in sweeping:
            # needs_target(r), without validating the env's own robot indices again.
            t = target[r]
            if count[r] < cells and (t < 0 or covered[r][t] or self._reached[r] or self._stuck[r]):
                self.set_target(r, self.scripted_target(r))

    def sensed(
        self, world: World, robot: int, seen: Neighbours, claimed: Callable[[], set[int]]
    ) -> int:
        """The nearest object ``robot`` senses that lies at its origin, unmoved, and that no
        other robot has committed to (``claimed``, asked only when something is in range), or
        -1. ``seen`` is this tick's sensing of every not-delivered object (see the env)."""
        ids = seen.of(robot)
        if not len(ids):
            return -1
        status, moving = world.object_status, world.object_moving
        taken = claimed()
        px, py = world.robot_positions[robot].tolist()
        best, best_d = -1, math.inf
        for obj in ids.tolist():
            if status[obj] != AT_ORIGIN or moving[obj] or obj in taken:
                continue
            ox, oy = world.object_positions[obj].tolist()
            d = (ox - px) ** 2 + (oy - py) ** 2
            if d < best_d:
                best, best_d = obj, d
        return best

    def _robot(self, robot: int) -> int:
        n = len(self._covered)
        if isinstance(robot, bool) or not isinstance(robot, int | np.integer):
            raise ValueError(f"robot must be an int, got {robot!r}")
        if not 0 <= robot < n:
            raise ValueError(f"robot must be in [0, {n}), got {robot}")
        return int(robot)
