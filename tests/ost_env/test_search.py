"""The search module on its own: coverage, the scripted sweep, targets and their validation."""

from __future__ import annotations

import math

import numpy as np
import pytest

from ost_env.modules.search import STUCK_SECONDS, SearchModule
from ost_env.world import REACHED, PhysicsParams, partition

P = PhysicsParams()


def module(n: int = 4, **params: float) -> SearchModule:
    p = PhysicsParams(**params) if params else P
    return SearchModule(p, partition(n, p.area_width, p.area_height))


def positions(search: SearchModule, robot: int, xy: tuple[float, float]) -> np.ndarray:
    """Every robot at its home point, ``robot`` at ``xy``."""
    pos = search.home.copy()
    pos[robot] = xy
    return pos


def visit(search: SearchModule, robot: int, cell: int) -> None:
    """One sweeping tick of ``robot`` standing on the centre of ``cell``."""
    search.sweep(positions(search, robot, tuple(search.cell_centres(robot)[cell])), [robot])


def test_scripted_sweep_visits_the_cells_in_boustrophedon_order() -> None:
    search = module()
    search.sweep(search.home, [0])
    seen = []
    while not search.finished(0):
        target = search.target(0)
        np.testing.assert_array_equal(search.goal[0], search.cell_centres(0)[target])
        seen.append(target)
        visit(search, 0, target)
    # The default 10 m subarea: 6 x 6 cells; rows along x, alternating, from the bottom left.
    assert seen == [r * 6 + (c if r % 2 == 0 else 5 - c) for r in range(6) for c in range(6)]
    assert search.progress()[0] == 1.0 and search.target(0) == -1
    np.testing.assert_array_equal(search.goal[0], search.home[0])
    assert not search.needs_target(0)
    with pytest.raises(ValueError, match="covered every cell"):
        search.scripted_target(0)


def test_after_a_detour_the_sweep_goes_back_to_the_first_uncovered_cell() -> None:
    search = module()
    for cell in (0, 1, 2):
        visit(search, 0, cell)
    # A detour takes the robot into the fourth row, where it covers a cell on the way.
    visit(search, 0, 21)
    assert search.covered_of(0)[[0, 1, 2, 21]].all()
    assert search.covered_of(0).sum() == 4
    assert search.target(0) == 3  # back to the lane it left, not on from where it is
    visit(search, 0, 3)
    assert search.target(0) == 4


def test_coverage_counts_only_sweeping_robots_and_their_own_cells() -> None:
    search = module()
    centre = tuple(search.cell_centres(0)[7])
    # Robot 1 stands on robot 0's cell 7: robot 0's coverage does not change.
    search.update(positions(search, 1, centre), [1])
    assert not search.covered_of(0).any() and not search.covered_of(1).any()
    # Robot 0 stands there but is not sweeping.
    search.update(positions(search, 0, centre), [])
    assert not search.covered_of(0).any()
    search.update(positions(search, 0, centre), [0])
    assert np.flatnonzero(search.covered_of(0)).tolist() == [7]
    assert search.progress()[0] == pytest.approx(1 / 36)
    np.testing.assert_array_equal(search.resume[0], centre)
    np.testing.assert_array_equal(search.resume[1], centre)  # robot 1 swept there
    np.testing.assert_array_equal(search.resume[2], search.home[2])


def test_a_point_between_cells_covers_exactly_the_cells_it_sees_whole() -> None:
    search = module(n=1, area_width=6.0, area_height=6.0, sensing_radius=2.5)
    rows, cols = search.grids[0].rows, search.grids[0].cols
    assert (rows, cols) == (2, 2)  # 3 m cells: half-diagonal 2.12 + 0.3 <= 2.5
    # From the middle every corner of every cell is within hypot(3, 3) = 4.24 > 2.5: none.
    search.update(np.array([[3.0, 3.0]]), [0])
    assert not search.covered_of(0).any()
    # From (1.5, 1.5) the lower-left cell's corners are 2.12 away, the others' farther.
    search.update(np.array([[1.5, 1.5]]), [0])
    assert search.covered_of(0).tolist() == [True, False, False, False]


def test_set_target_validates_before_changing_anything() -> None:
    search = module()
    visit(search, 0, 0)  # covers cell 0, targets cell 1
    before = (search.target(0), search.goal.copy())
    bad = [(0, -1), (0, 36), (0, 0), (0, True), (0, 1.0), (0, "1"), (4, 1), (-1, 1), (True, 1)]
    for robot, cell in bad:
        with pytest.raises(ValueError, match=r"cell|robot") as info:
            search.set_target(robot, cell)  # type: ignore[arg-type]
        assert (search.target(0), search.goal.tolist()) == (before[0], before[1].tolist()), info
    with pytest.raises(ValueError, match="already covered"):
        search.set_target(0, 0)
    search.set_target(0, np.int64(35))
    assert search.target(0) == 35
    np.testing.assert_array_equal(search.goal[0], search.cell_centres(0)[35])
    assert not search.needs_target(0)


def test_a_learned_choice_is_kept_until_it_is_covered() -> None:
    search = module()
    search.set_target(0, 20)
    search.sweep(search.home, [0])  # the robot is far from cell 20: its choice stands
    assert search.target(0) == 20
    visit(search, 0, 20)
    assert search.target(0) == 0  # then the scripted sweep takes over where nothing is covered


def test_a_blocked_target_is_given_up_and_retried_last() -> None:
    search = module()
    patience = math.ceil(STUCK_SECONDS / P.dt)
    visit(search, 0, 0)
    assert search.target(0) == 1
    # The robot makes no headway towards cell 1 (something stands on it): the first tick there
    # is where it stands, the next ``patience`` bring it no closer.
    stuck_at = positions(search, 0, (0.9, 0.9))
    for _ in range(patience + 1):
        assert search.target(0) == 1
        search.sweep(stuck_at, [0])
    assert search.stuck_events == 1
    assert search.target(0) == 2  # the next cell of the order
    # Cover everything but cell 1: the sweep comes back to it.
    for cell in search.grids[0].order[2:]:
        visit(search, 0, cell)
    assert search.target(0) == 1 and not search.finished(0)
    visit(search, 0, 1)
    assert search.finished(0)


def test_steady_headway_is_not_stuck() -> None:
    search = module()
    search.sweep(search.home, [0])
    search.set_target(0, 35)  # the far corner: many ticks away
    start, goal = search.home[0], search.cell_centres(0)[35]
    for t in range(1, 200):  # 0.06 m a tick, slower than top speed: still headway
        p = start + (goal - start) * min(1.0, t * 0.06 / np.hypot(*(goal - start)))
        search.update(positions(search, 0, tuple(p)), [0])
        if search.covered_of(0)[35]:
            break
        assert not search.needs_target(0), t
    assert search.stuck_events == 0


def test_reached_means_within_reached_of_the_centre() -> None:
    search = module()
    visit(search, 0, 0)
    cx, cy = search.cell_centres(0)[1]
    search.update(positions(search, 0, (cx - REACHED + 1e-9, cy)), [0])
    assert search.covered_of(0)[1] and search.needs_target(0)


def test_grid_too_fine_for_the_sensing_radius_is_rejected() -> None:
    with pytest.raises(ValueError, match="sensing_radius"):
        module(robot_radius=0.1, sensing_radius=0.25)
    with pytest.raises(ValueError, match="rects"):
        SearchModule(P, np.zeros((0, 4)))


def test_an_area_with_too_many_cells_is_rejected_when_the_env_is_made() -> None:
    from ost_env import ost_v0

    # The config refuses both before any env exists: an area beyond its 1000 m bound, and a
    # sensing radius that cuts an area within bounds into too many cells.
    with pytest.raises(ValueError, match="area_width"):
        ost_v0.parallel_env(area_width=2500.0, area_height=2500.0, n_objects=0)
    with pytest.raises(ValueError, match="coverage cells"):
        ost_v0.parallel_env(
            area_width=1000.0, area_height=1000.0, n_objects=0, sensing_radius=0.8, robot_radius=0.1
        )
