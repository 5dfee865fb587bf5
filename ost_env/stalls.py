"""A stall detector that looks at the world only: is anything getting anywhere?

Progress at a tick is one of:

- an object got closer to its destination: its distance to its destination is more than
  ``object_eps`` below the best (smallest) distance it has had in the episode, where
  ``object_eps`` is a fifth of what a carried object covers in :data:`OBJECT_WINDOW` ticks at
  the carrying speed (:func:`object_progress`: 0.5 m at the defaults). Resting and delivered
  objects never move, so only carried ones can progress. A group pressed against an obstacle
  and shaking back and forth (12 cm every few ticks, seen) does not beat its best, and neither
  does a group circling for ever round obstacles it cannot pass (N = 2, M = 4, n_max = 2 in
  8 m x 8 m, seed 258: a net displacement of metres every few seconds, never closer than
  3.3 m), while a group slowed to a fifth of its speed still progresses;
- a robot got closer to its goal: its distance to its current navigation goal is more than
  :data:`PROGRESS_EPS` below the best (smallest) distance it has had to that same goal. The best
  distance is reset, without counting as progress, whenever the goal changes (a new waypoint,
  a new job, a new place around the object) or the robot has no goal (it stands awaiting an
  answer, or rides with a carried object). A robot pushed back and forth by others therefore
  makes no progress until it beats its own best, and a robot standing at its goal (a requester
  waiting at its object, an idle robot at home) makes none at all.

A *stall* is a run of at least K consecutive ticks without progress, whatever the protocol states
say. Where nothing moves, the protocol changes course only when one of the cooperation module's
timers fires (a robot standing still senses nothing new): a deadlock the protocol resolves keeps
the world still for at most the wait timeout, then the blocked timeout, then a message round
trip, before some robot gives up its place and moves. :func:`stall_threshold` sets K just past
that (and at least :data:`MIN_STALL_TICKS`), so a stall is a standstill the protocol's timeouts
did not end: a deadlock it never resolves, a helper wedged short of its place while its group
counts as complete, an episode whose remaining robots all stand idle at home with objects left
undelivered. A robot standing at its goal is no progress, so a requester waiting at its object
does not end a run; its helpers' approach does.

The detector counts the stalls, the ticks inside them (a run counts whole once it reaches K)
and the longest run without progress (a measure that needs no K).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ost_env.capabilities.jit import kernel
from ost_env.config import OSTConfig

MIN_STALL_TICKS = 200
"""The least K: 20 s at the default 0.1 s tick, in which a free robot covers 20 m (the default
area's width) and a carried object 10 m. Working episodes make progress every few ticks (an
approach gains 1 cm per 0.1 s); over 100 default seeds no run without progress reached 50 ticks
outside deadlocks."""

PROGRESS_EPS = 0.01
"""Metres a robot must gain on its best distance to its goal to count as progress: a tenth of a
free robot's travel in one default tick, above the solver's contact jitter (under 5 mm)."""

OBJECT_WINDOW = 50
"""Ticks of carrying at full speed of which a fifth makes ``object_eps`` (5 s at the default
tick)."""

OBJECT_FRACTION = 0.2
"""The share of its full-speed travel over the window an object must gain on its best distance
to its destination to get closer."""

OBJECT_EPS = 0.1
"""The detector's default ``object_eps`` in metres (the env passes :func:`object_progress`)."""


def object_progress(config: OSTConfig) -> float:
    """``object_eps`` for ``config``: :data:`OBJECT_FRACTION` of the distance a carried object
    covers in :data:`OBJECT_WINDOW` ticks (0.2 x 0.5 m/s x 0.1 s x 50 = 0.5 m at the defaults)."""
    return OBJECT_FRACTION * config.carry_speed * config.dt * OBJECT_WINDOW


def stall_threshold(config: OSTConfig) -> int:
    """K for ``config``: one tick more than the wait timeout, the blocked timeout and a message
    round trip together, and at least :data:`MIN_STALL_TICKS`; 864 ticks (86.4 s) at the
    defaults."""
    timers = config.wait_timeout_ticks + config.blocked_timeout_ticks + 2 * config.latency
    return max(MIN_STALL_TICKS, timers + 1)


class StallDetector:
    """Tracks progress tick by tick; see the module docstring for the definition.

    ``update`` takes the world after a tick's physics: robot positions, each robot's navigation
    goal and whether it has one (``active``), and object positions; the objects' destinations
    are fixed at construction.
    """

    def __init__(
        self,
        n_robots: int,
        object_positions: NDArray[np.float64],
        object_destinations: NDArray[np.float64],
        threshold: int = MIN_STALL_TICKS,
        robot_eps: float = PROGRESS_EPS,
        object_eps: float = OBJECT_EPS,
    ) -> None:
        if isinstance(n_robots, bool) or not isinstance(n_robots, int) or n_robots < 1:
            raise ValueError(f"n_robots must be an int >= 1, got {n_robots!r}")
        if isinstance(threshold, bool) or not isinstance(threshold, int) or threshold < 1:
            raise ValueError(f"threshold must be an int >= 1 tick, got {threshold!r}")
        for name, eps in (("robot_eps", robot_eps), ("object_eps", object_eps)):
            if not (isinstance(eps, int | float) and np.isfinite(eps) and eps > 0):
                raise ValueError(f"{name} must be a finite number > 0 (metres), got {eps!r}")
        positions = np.asarray(object_positions, dtype=np.float64)
        if positions.ndim != 2 or positions.shape[1] != 2:
            raise ValueError(f"object_positions must have shape (M, 2), got {positions.shape}")
        destinations = np.asarray(object_destinations, dtype=np.float64)
        if destinations.shape != positions.shape:
            raise ValueError(
                f"object_destinations must have the shape of object_positions "
                f"{positions.shape}, got {destinations.shape}"
            )
        self.threshold = threshold
        self.robot_eps = float(robot_eps)
        self.object_eps = float(object_eps)
        self.n_robots = n_robots
        self._destinations = destinations.copy()
        self._last = positions.copy()  # the object positions of the last tick
        gap = positions - destinations
        self._object_best = np.sqrt(gap[:, 0] * gap[:, 0] + gap[:, 1] * gap[:, 1])
        self._goal = np.zeros((n_robots, 2), dtype=np.float64)  # the goal each best is for
        self._has_goal = np.zeros(n_robots, dtype=np.bool_)
        self._best = np.full(n_robots, np.inf, dtype=np.float64)
        self._eps = np.array((self.robot_eps, self.object_eps))
        self.run = 0  # ticks since the last progress
        self.count = 0  # stalls: runs that reached the threshold
        self.ticks = 0  # ticks inside stalls
        self.longest = 0  # longest run without progress
        self.progressed = False  # whether the last tick made progress

    @property
    def stalled(self) -> bool:
        """Whether the world is in a stall now (no progress for ``threshold`` ticks or more)."""
        return self.run >= self.threshold

    def update(
        self,
        robot_positions: NDArray[np.float64],
        goals: NDArray[np.float64],
        active: NDArray[np.bool_],
        object_positions: NDArray[np.float64],
    ) -> bool:
        """Account one tick; returns whether it made progress."""
        progress = _progress(
            np.ascontiguousarray(robot_positions, dtype=np.float64),
            np.ascontiguousarray(goals, dtype=np.float64),
            np.ascontiguousarray(active, dtype=np.bool_),
            np.ascontiguousarray(object_positions, dtype=np.float64),
            self._goal,
            self._has_goal,
            self._best,
            self._last,
            self._object_best,
            self._destinations,
            self._eps,
        )
        self._account(progress)
        return progress

    def _account(self, progress: bool) -> None:
        self.progressed = progress
        if progress:
            self.run = 0
            return
        self.run += 1
        if self.run == self.threshold:
            self.count += 1
            self.ticks += self.run
        elif self.run > self.threshold:
            self.ticks += 1
        self.longest = max(self.longest, self.run)

    def record(self) -> dict[str, Any]:
        """The episode record's stall entries."""
        return {
            "stalls": self.count,
            "stalled_ticks": self.ticks,
            "longest_no_progress_ticks": self.longest,
        }


@kernel
def _progress(
    robots: NDArray[np.float64],
    goals: NDArray[np.float64],
    active: NDArray[np.bool_],
    objects: NDArray[np.float64],
    goal_of: NDArray[np.float64],
    has_goal: NDArray[np.bool_],
    best: NDArray[np.float64],
    last: NDArray[np.float64],
    object_best: NDArray[np.float64],
    destinations: NDArray[np.float64],
    eps: NDArray[np.float64],
) -> bool:
    """One tick's progress, updating the bests in place: an active robot closer to the goal it
    had last tick by more than ``eps[0]`` (a new goal, or none, starts a new best without
    progress), or an object closer to its destination than ever by more than ``eps[1]``."""
    progress = False
    for i in range(robots.shape[0]):
        if not active[i]:
            has_goal[i] = False
            continue
        gx = goals[i, 0]
        gy = goals[i, 1]
        dist = math.hypot(robots[i, 0] - gx, robots[i, 1] - gy)
        if not (has_goal[i] and goal_of[i, 0] == gx and goal_of[i, 1] == gy):
            has_goal[i] = True
            goal_of[i, 0] = gx
            goal_of[i, 1] = gy
            best[i] = dist
        elif dist < best[i] - eps[0]:
            best[i] = dist
            progress = True
    # Resting and delivered objects never change a bit: on a tick where none moved, none can
    # have got closer.
    for j in range(objects.shape[0]):
        x = objects[j, 0]
        y = objects[j, 1]
        if x == last[j, 0] and y == last[j, 1]:
            continue
        last[j, 0] = x
        last[j, 1] = y
        dx = x - destinations[j, 0]
        dy = y - destinations[j, 1]
        dist = math.sqrt(dx * dx + dy * dy)
        if dist < object_best[j] - eps[1]:
            object_best[j] = dist
            progress = True
    return progress
