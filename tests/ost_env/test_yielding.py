"""Free robots make way for carried groups (ost_env.modules.yielding): a goal in a group's path
moves to the edge of the path, on its own side; other goals are left alone. The oracle is plain
geometry: the goal's offset from the group's centre line along its heading."""

from __future__ import annotations

import math

import numpy as np
import pytest

from ost_env import ost_v0
from ost_env.modules.yielding import YIELD_AHEAD, YIELD_CLEARANCE, make_way
from ost_env.world import ObjectSpec, PhysicsParams, World

P = PhysicsParams()


def _moving_group() -> World:
    """Object 0 (n = 2) at (5, 10) carried east toward (18, 10) by robots 0 and 1; robots 2, 3
    free, far off the path."""
    ring = P.object_radius(2) + P.robot_radius + 0.05
    starts = [(5.0, 10.0 + ring), (5.0, 10.0 - ring), (1.0, 1.0), (1.0, 2.0)]
    w = World(P, np.array(starts), [ObjectSpec((5.0, 10.0), (18.0, 10.0), 2)])
    w.grasp(0, 0)
    w.grasp(1, 0)
    for _ in range(3):
        w.step(np.zeros((4, 2)))
    assert w.robot_velocities[0, 0] > 0.4 * P.carry_speed  # under way, heading east
    return w


def _band(w: World) -> float:
    cy = float(w.object_positions[0, 1])
    extent = max(abs(float(w.robot_positions[i, 1]) - cy) + P.robot_radius for i in (0, 1))
    return extent + P.robot_radius + YIELD_CLEARANCE


def test_a_goal_ahead_in_the_path_moves_to_the_edge_on_its_side() -> None:
    w = _moving_group()
    cx, cy = (float(v) for v in w.object_positions[0])
    half = _band(w)
    goals = np.array([[0.0, 0.0], [0.0, 0.0], [cx + 2.0, cy + 0.1], [cx + 1.5, cy - 0.2]])
    before = goals.copy()
    out = make_way(w, goals, np.ones(4, dtype=bool), np.full(4, -1, dtype=np.intp))
    assert np.array_equal(goals, before), "the caller's goals must not change"
    # Same distance ahead, moved sideways to the band's edge, each on its own side.
    assert out[2, 0] == pytest.approx(cx + 2.0, abs=1e-3)
    assert out[2, 1] == pytest.approx(cy + half, abs=1e-3)
    assert out[3, 0] == pytest.approx(cx + 1.5, abs=1e-3)
    assert out[3, 1] == pytest.approx(cy - half, abs=1e-3)


def test_goals_behind_beside_or_far_ahead_of_the_path_and_other_robots_are_left_alone() -> None:
    w = _moving_group()
    cx, cy = (float(v) for v in w.object_positions[0])
    half = _band(w)
    cases = [
        (cx - 2.0, cy),  # behind the group
        (cx + 1.0, cy + half + 0.05),  # beside the path
        (cx + half + YIELD_AHEAD + 0.5, cy),  # further ahead than YIELD_AHEAD
    ]
    for goal in cases:
        goals = np.array([[0.0, 0.0], [0.0, 0.0], goal, [cx + 1.0, cy]])
        active = np.array([True, True, True, False])  # robot 3 stands: no goal to move
        out = make_way(w, goals, active, np.full(4, -1, dtype=np.intp))
        assert np.array_equal(out[2], goals[2]), goal
        assert np.array_equal(out[3], goals[3])
    # A robot heading for an object (its approach place) keeps its goal.
    goals = np.array([[0.0, 0.0], [0.0, 0.0], [cx + 1.0, cy], [cx + 1.0, cy]])
    out = make_way(w, goals, np.ones(4, dtype=bool), np.array([-1, -1, 0, -1], dtype=np.intp))
    assert np.array_equal(out[2], goals[2]) and not np.array_equal(out[3], goals[3])


def test_the_other_side_is_taken_where_the_own_side_is_outside_the_area() -> None:
    # A group carried along the bottom wall: a goal just below its centre line goes above.
    ring = P.object_radius(2) + P.robot_radius + 0.05
    y = P.object_radius(2) + 0.05
    starts = [(5.0 - ring, y), (5.0 + ring, y), (1.0, 15.0)]
    w = World(P, np.array(starts), [ObjectSpec((5.0, y), (18.0, y), 2)])
    w.grasp(0, 0)
    w.grasp(1, 0)
    for _ in range(3):
        w.step(np.zeros((3, 2)))
    cx, cy = (float(v) for v in w.object_positions[0])
    goals = np.array([[0.0, 0.0], [0.0, 0.0], [cx + 2.5, cy - 0.05]])
    out = make_way(w, goals, np.ones(3, dtype=bool), np.full(3, -1, dtype=np.intp))
    assert out[2, 1] > cy + ring and P.robot_radius <= out[2, 1] <= P.area_height
    assert math.isclose(out[2, 0], cx + 2.5, abs_tol=1e-3)


def test_nothing_carried_returns_the_goals_themselves() -> None:
    w = World(P, np.array([(3.0, 3.0)]), [ObjectSpec((5.0, 5.0), (9.0, 9.0), 2)])
    goals = np.array([[5.0, 5.0]])
    assert make_way(w, goals, np.ones(1, dtype=bool), np.full(1, -1, dtype=np.intp)) is goals


@pytest.mark.slow
def test_n6_nmax6_seed34_idle_robot_at_home_no_longer_wedges_a_group() -> None:
    """Before: robot 0, IDLE at its home in the corner, was pushed by the group carrying object
    5 down the left wall into the notch between the object, a holder and the bottom wall; the
    group pressed on it for the rest of the episode (stall of 8,272 ticks, 5 of 8 delivered)."""
    env = ost_v0.parallel_env(n_robots=6, n_max=6)
    env.reset(seed=34)
    while env.agents:
        env.step({a: 0 for a in env.agents})
    record = env.episode_record()
    assert record["completed"] and record["stalls"] == 0
