"""The search module: sweeps the robot's own subarea and recognises objects (D- events)."""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
from numpy.typing import NDArray

from ost_env.capabilities.sensing import Neighbours
from ost_env.world.layout import sweep_waypoints
from ost_env.world.params import PhysicsParams
from ost_env.world.physics import AT_ORIGIN, World

REACHED = 0.3
"""A waypoint, the home point or the resume point counts as reached within this distance (m)."""


class SearchModule:
    """Per robot: its sweep waypoints, how far it has got, and where its sweep stopped."""

    def __init__(self, params: PhysicsParams, rects: NDArray[np.float64]) -> None:
        self.params = params
        self.waypoints = [
            sweep_waypoints(rect, params.lane_spacing, params.sweep_margin) for rect in rects
        ]
        self.n_waypoints = np.array([len(w) for w in self.waypoints], dtype=np.int64)
        self.next = np.zeros(len(rects), dtype=np.int64)
        self.home = np.array([w[0] for w in self.waypoints], dtype=np.float64)
        self.resume = self.home.copy()
        self.goal = self.home.copy()  # each robot's current sweep goal
        self._lanes = [[(float(x), float(y)) for x, y in w] for w in self.waypoints]

    def finished(self, robot: int) -> bool:
        return bool(self.next[robot] >= self.n_waypoints[robot])

    def progress(self) -> NDArray[np.float64]:
        """Fraction of its waypoints each robot has passed."""
        return self.next / np.maximum(self.n_waypoints, 1)

    def sweep(self, positions: NDArray[np.float64], sweeping: list[int]) -> None:
        """Advance the robots in ``sweeping`` past reached waypoints; remember where they are."""
        if not sweeping:
            return
        xy = positions.tolist()
        reached = REACHED * REACHED
        for robot in sweeping:
            k = int(self.next[robot])
            lanes = self._lanes[robot]
            x, y = xy[robot]
            if k < len(lanes):
                wx, wy = lanes[k]
                if (x - wx) ** 2 + (y - wy) ** 2 <= reached:
                    k += 1
                    self.next[robot] = k
                    if k < len(lanes):
                        self.goal[robot] = lanes[k]
            self.resume[robot] = (x, y)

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
