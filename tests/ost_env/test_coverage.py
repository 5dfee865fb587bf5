"""Exhaustive search, checked from outside: when a robot's C-subarea-searched holds, every point of
its subarea has been within sensing range of the robot itself on some tick it was sweeping.

The oracle knows nothing of cells. It records each robot's position on every tick its behaviour
is SWEEP (the position the tick starts from, which is where the robot senses from that tick) and
marks the points of a fine lattice over the robot's own rect that lie within the sensing radius of
it. Other robots' paths never count. The moment the search module says a robot's subarea is
searched, every lattice point of it must be marked. So that every episode tests something, also
before that (an episode often ends before the last sweep does): every lattice point in or on a
cell the module says is covered must be marked.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pytest

from ost_env import ost_v0
from ost_env.modules import Behaviour, behaviours_of

LATTICE = 0.1
"""Spacing of the oracle's lattice (m); its points include the rect's edges and corners."""


def _cells_of(points: np.ndarray, edges: tuple[float, ...]) -> tuple[np.ndarray, np.ndarray]:
    """The two cell indices along one axis a point may lie in (equal unless on an inner edge)."""
    e = np.asarray(edges)
    top = len(e) - 2
    return (
        np.clip(np.searchsorted(e, points, side="right") - 1, 0, top),
        np.clip(np.searchsorted(e, points, side="left") - 1, 0, top),
    )


class CoverageOracle:
    def __init__(self, env: Any) -> None:
        self.radius = float(env.world.params.sensing_radius)
        self.lattice = []
        self.cells = []
        for robot, (x0, y0, x1, y1) in enumerate(np.asarray(env.rects).tolist()):
            xs = np.linspace(x0, x1, math.ceil((x1 - x0) / LATTICE) + 1)
            ys = np.linspace(y0, y1, math.ceil((y1 - y0) / LATTICE) + 1)
            self.lattice.append((xs, ys, np.zeros((len(ys), len(xs)), dtype=bool)))
            grid = env.search.grids[robot]
            (ca, cb), (ra, rb) = _cells_of(xs, grid.xs), _cells_of(ys, grid.ys)
            cols = grid.cols
            # For every lattice point (row j, column i) the up to 4 cells it lies in or on.
            self.cells.append([r[:, None] * cols + c[None, :] for r in (ra, rb) for c in (ca, cb)])
        self.checked: dict[int, int] = {}  # robot -> tick its subarea was declared searched
        self.cell_checks = 0
        self._start = env.world.robot_positions.copy()

    def check_covered_cells(self, env: Any) -> None:
        for robot in range(len(env.robots)):
            covered = env.search.covered_of(robot)
            xs, ys, seen = self.lattice[robot]
            claimed = np.zeros_like(seen)
            for index in self.cells[robot]:
                claimed |= covered[index]
            bad = np.argwhere(claimed & ~seen)
            assert not len(bad), (
                f"tick {env.tick}: robot {robot}'s covered cells hold {len(bad)} points it never "
                f"had in range, e.g. {[(float(xs[i]), float(ys[j])) for j, i in bad[:3]]}"
            )
            self.cell_checks += int(claimed.sum())

    def before(self, env: Any) -> None:
        self._start = env.world.robot_positions.copy()

    def after(self, env: Any) -> None:
        r2 = self.radius * self.radius
        for robot, agent in enumerate(env.robots):
            if behaviours_of(env.script)[agent.state] is Behaviour.SWEEP:
                x, y = self._start[robot].tolist()
                xs, ys, seen = self.lattice[robot]
                i0, i1 = np.searchsorted(xs, [x - self.radius, x + self.radius], side="left")
                j0, j1 = np.searchsorted(ys, [y - self.radius, y + self.radius], side="left")
                i1, j1 = min(i1 + 1, len(xs)), min(j1 + 1, len(ys))
                dx2 = (xs[i0:i1] - x) ** 2
                dy2 = (ys[j0:j1] - y) ** 2
                seen[j0:j1, i0:i1] |= dy2[:, None] + dx2[None, :] <= r2
        for robot in range(len(env.robots)):
            if robot not in self.checked and env.search.finished(robot):
                xs, ys, seen = self.lattice[robot]
                missed = np.argwhere(~seen)
                assert not len(missed), (
                    f"robot {robot} declared its subarea searched at tick {env.tick} with "
                    f"{len(missed)} of {seen.size} points never in range, e.g. "
                    f"{[(float(xs[i]), float(ys[j])) for j, i in missed[:3]]}"
                )
                self.checked[robot] = env.tick


def run_checked(
    seed: int, every: int = 10, **config: Any
) -> tuple[CoverageOracle, dict[str, Any] | None]:
    """Play one episode under the oracle, until it ends or every subarea is searched; the covered
    cells are checked every ``every`` ticks and at the end."""
    env = ost_v0.parallel_env(**config)
    env.reset(seed=seed)
    oracle = CoverageOracle(env)
    record = None
    while env.agents and len(oracle.checked) < len(env.robots):
        oracle.before(env)
        env.step({a: 0 for a in env.agents})
        oracle.after(env)
        if env.tick % every == 0:
            oracle.check_covered_cells(env)
        record = None if env.agents else env.episode_record()
    oracle.check_covered_cells(env)
    return oracle, record


# Strips (N = 1, 3), a grid (N = 6) and three area shapes; objects enough to make the robots
# leave their sweep and come back (to carry, to help), and for N = 6 also to keep the episode
# going until most sweeps have finished.
FAST = [
    ({"n_robots": 1, "area_width": 9.0, "area_height": 7.0, "n_objects": 3, "n_max": 1}, 0, 0),
    ({"n_robots": 3, "area_width": 12.0, "area_height": 12.0, "n_objects": 6, "n_max": 3}, 1, 0),
    ({"n_robots": 6, "area_width": 15.0, "area_height": 12.0, "n_objects": 18, "n_max": 3}, 3, 3),
]


@pytest.mark.parametrize(("config", "seed", "finished"), FAST)
def test_covered_cells_and_searched_subareas_were_seen_by_their_own_robot(
    config: dict[str, Any], seed: int, finished: int
) -> None:
    oracle, _ = run_checked(seed, **config)
    assert oracle.cell_checks > 0
    # Sweeps that finished before the last delivery ended the episode were checked whole.
    assert len(oracle.checked) >= finished, oracle.checked


SHAPES = [(20.0, 20.0), (30.0, 12.0), (12.0, 24.0)]


@pytest.mark.slow
@pytest.mark.parametrize("n", range(1, 10))
def test_coverage_over_many_seeds_and_partitions(n: int) -> None:
    finished = 0
    for width, height in SHAPES:
        for seed in range(3):
            oracle, _ = run_checked(
                100 * n + seed,
                n_robots=n,
                area_width=width,
                area_height=height,
                n_objects=3 * n,
                n_max=min(n, 3),
                max_cycles=20_000,
            )
            assert oracle.cell_checks > 0
            finished += len(oracle.checked)
    print(f"\nN = {n}: {finished} of {9 * n} sweeps finished before their episode ended")
    if n > 1:  # one robot always ends the episode before its sweep: it delivers the last object
        assert finished >= 1


@pytest.mark.parametrize("seed", [11133, 9503])
def test_lane_skip_repro_seeds_complete(seed: int) -> None:
    """Issue 8: after a detour the lane sweep skipped the rest of its lane and never found an
    object (all robots IDLE until truncation at 50,000 ticks). Both episodes complete now."""
    env = ost_v0.parallel_env(n_robots=8, n_objects=16, n_max=1, max_cycles=50_000)
    env.reset(seed=seed)
    while env.agents:
        env.step({a: 0 for a in env.agents})
    record = env.episode_record()
    assert record["completed"], record
    assert record["ticks"] < 10_000, record
