"""The stall detector on hand-made position sequences whose progress ticks are known exactly.

Every case runs with one robot and with 40, where the 39 extra robots have no goal and so never
make progress.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from ost_env.config import OSTConfig
from ost_env.stalls import (
    MIN_STALL_TICKS,
    OBJECT_EPS,
    OBJECT_WINDOW,
    PROGRESS_EPS,
    StallDetector,
    object_progress,
    stall_threshold,
)

GOAL = (10.0, 10.0)


class Scene:
    """One tracked robot (index 0) among ``n`` and ``m`` objects; everything else stands still."""

    def __init__(self, n: int, m: int = 1, threshold: int = MIN_STALL_TICKS) -> None:
        self.n = n
        self.robots = np.zeros((n, 2))
        self.goals = np.zeros((n, 2))
        self.active = np.zeros(n, dtype=bool)
        self.objects = np.full((m, 2), 5.0)
        # every destination lies far east: moving east is getting closer
        self.destinations = self.objects + np.array([100.0, 0.0])
        self.detector = StallDetector(n, self.objects, self.destinations, threshold=threshold)

    def tick(
        self,
        distance: float | None = None,
        goal: tuple[float, float] = GOAL,
        objects: np.ndarray | None = None,
    ) -> bool:
        """Robot 0 at ``distance`` west of ``goal`` (None: it has no goal this tick)."""
        self.active[0] = distance is not None
        if distance is not None:
            self.goals[0] = goal
            self.robots[0] = (goal[0] - distance, goal[1])
        if objects is not None:
            self.objects = objects
        return self.detector.update(self.robots, self.goals, self.active, self.objects)


@pytest.fixture(params=[1, 40], ids=["one", "forty"])
def n(request: pytest.FixtureRequest) -> int:
    return int(request.param)


def test_constants_are_documented_values():
    assert MIN_STALL_TICKS == 200 and PROGRESS_EPS == 0.01
    assert OBJECT_EPS == 0.1 and OBJECT_WINDOW == 50


@pytest.mark.parametrize(
    "config,expected",
    [
        # wait timeout ceil(1.5 x sqrt(20^2 + 20^2) / 0.5 m/s / 0.1 s) = 849, blocked 2 + 10
        ({}, 849 + 12 + 2 + 1),
        ({"wait_timeout": 1000, "blocked_timeout": 20, "latency": 2}, 1000 + 20 + 4 + 1),
        ({"wait_timeout": 100, "blocked_timeout": 20, "latency": 3}, MIN_STALL_TICKS),
        ({"area_width": 40.0, "area_height": 30.0}, 1500 + 12 + 2 + 1),
    ],
)
def test_threshold_outlasts_the_timeouts(config, expected):
    assert stall_threshold(OSTConfig(**config)) == expected


def test_steady_approach_is_progress_on_every_tick(n):
    scene = Scene(n)
    assert not scene.tick(5.0)  # the first tick with a goal only sets the best distance
    assert all(scene.tick(5.0 - 0.1 * k) for k in range(1, 40))
    assert scene.detector.run == 0 and scene.detector.longest == 1


def test_slow_approach_counts_once_the_gain_passes_epsilon(n):
    """0.003 m a tick: the gain on the best is 0.009 after 3 ticks, 0.012 after 4."""
    scene = Scene(n)
    scene.tick(5.0)
    progress = [scene.tick(5.0 - 0.003 * k) for k in range(1, 25)]
    assert [k for k, p in enumerate(progress, start=1) if p] == [4, 8, 12, 16, 20, 24]


def test_standing_at_the_goal_stalls_after_threshold_ticks(n):
    scene = Scene(n)
    flags = []
    for _ in range(MIN_STALL_TICKS + 50):
        scene.tick(0.0)
        flags.append(scene.detector.stalled)
    assert flags.index(True) == MIN_STALL_TICKS - 1  # stalled from the threshold-th tick on
    assert all(flags[MIN_STALL_TICKS - 1 :])
    d = scene.detector
    assert d.count == 1 and d.ticks == MIN_STALL_TICKS + 50 == d.longest
    assert d.record() == {
        "stalls": 1,
        "stalled_ticks": MIN_STALL_TICKS + 50,
        "longest_no_progress_ticks": MIN_STALL_TICKS + 50,
    }


def test_being_pushed_back_and_forth_is_no_progress(n):
    """Between 2.0 m and 2.5 m from the goal, never beating the best of 2.0 m."""
    scene = Scene(n)
    assert not any(scene.tick(2.0 + 0.5 * (k % 2)) for k in range(300))
    assert scene.detector.count == 1 and scene.detector.ticks == 300


def test_returning_to_the_best_distance_is_not_progress(n):
    scene = Scene(n)
    scene.tick(3.0)
    assert scene.tick(2.0)  # a gain of 1 m
    assert not scene.tick(2.6)  # pushed back
    assert not scene.tick(2.0)  # back where it was: no gain on the best
    assert not scene.tick(2.0 - PROGRESS_EPS / 2)
    assert scene.tick(2.0 - 1.5 * PROGRESS_EPS)


def test_a_new_goal_resets_the_best_without_counting(n):
    scene = Scene(n)
    scene.tick(5.0, goal=GOAL)
    other = (GOAL[0] + 4.0, GOAL[1])
    # Standing still while the goal switches back and forth: each switch starts a new best.
    assert not any(
        scene.tick(5.0 if k % 2 else 9.0, goal=GOAL if k % 2 else other) for k in range(9)
    )
    # Now at 9 m from ``other``, which stays: approaching it is progress.
    assert scene.tick(8.9, goal=other)


def test_goal_change_to_a_nearer_goal_is_not_progress(n):
    """A sweep waypoint reached: the next one may be nearer than the old best, which is not a
    gain (the best restarts at the new goal)."""
    scene = Scene(n)
    scene.tick(6.0, goal=GOAL)
    assert not scene.tick(0.5, goal=(GOAL[0] - 5.5, GOAL[1] + 1.0))


def test_no_goal_forgets_the_best(n):
    """A robot without a goal (standing for an answer, riding with an object) makes no progress;
    when its goal comes back, the best restarts where it is."""
    scene = Scene(n)
    scene.tick(3.0)
    assert not scene.tick(None)
    scene.robots[0] = (GOAL[0] - 1.0, GOAL[1])  # moved 2 m nearer while it had no goal
    assert not scene.tick(None)
    assert not scene.tick(1.0)  # the goal is back: a new best, not a gain of 2 m
    assert scene.tick(0.5)


def test_a_carried_object_is_progress_and_jitter_is_not(n):
    scene = Scene(n, m=3)
    base = scene.objects.copy()
    for k in range(1, 20):  # object 1 moves 0.04 m a tick towards its destination: it beats
        moved = base.copy()  # its best by more than 0.1 m at ticks 3, 6, 9, ...
        moved[1, 0] += 0.04 * k
        assert scene.tick(None, objects=moved) is (k % 3 == 0), k
    still = moved.copy()
    for k in range(300):  # object 2 jitters 4 mm either way around its place
        jitter = still.copy()
        jitter[2, 1] += 0.004 * (-1) ** k
        assert not scene.tick(None, objects=jitter), k
    # the run started after tick 18, the last progress: 1 + 300 ticks, counted whole
    assert scene.detector.count == 1 and scene.detector.ticks == scene.detector.run == 301


def test_moving_away_from_the_destination_is_no_progress(n):
    scene = Scene(n, m=1)
    start = scene.objects.copy()
    for k in range(1, 301):
        away = start.copy()
        away[0, 0] -= 0.05 * k
        assert not scene.tick(None, objects=away), k
    assert scene.detector.count == 1


def test_slow_object_drift_counts_each_time_it_gains_epsilon(n):
    """0.003 m a tick towards the destination: past OBJECT_EPS (0.1 m) first at tick 34
    (0.102 m), then each time it gains another 0.1 m on that best (ticks 68, 102)."""
    scene = Scene(n, m=1)
    start = scene.objects.copy()
    progress = []
    for k in range(1, 121):
        drift = start.copy()
        drift[0, 0] += 0.003 * k
        progress.append(scene.tick(None, objects=drift))
    assert [k for k, p in enumerate(progress, start=1) if p] == [34, 68, 102]


def test_a_group_circling_round_what_it_cannot_pass_is_a_stall():
    """N = 2, M = 4, n_max = 2 in 8 m x 8 m, seed 258: the group carried its object round and
    round for 9,900 ticks, metres of net displacement every few seconds, never closer to its
    destination than 3.3 m. Here: 10 laps of a circle of radius 2 m at the carrying speed,
    centred 7 m from the destination; only the first half lap (from 9 m to 5 m) gets closer."""
    objects = np.array([[9.0, 0.0]])
    destination = np.array([[0.0, 0.0]])
    detector = StallDetector(1, objects, destination, threshold=864, object_eps=0.5)
    idle = np.zeros(1, dtype=bool)
    lap = int(2 * math.pi * 2.0 / 0.05)  # ticks per lap at 0.05 m a tick
    progress = []
    for k in range(1, 10 * lap):
        a = 2 * math.pi * k / lap
        at = np.array([[7.0 + 2.0 * math.cos(a), 2.0 * math.sin(a)]])
        progress.append(detector.update(np.zeros((1, 2)), np.zeros((1, 2)), idle, at))
    last = max(k for k, p in enumerate(progress, start=1) if p)
    assert last <= lap // 2 + 1 and sum(progress) >= 7  # 4 m gained in steps of 0.5 m
    assert detector.count == 1 and detector.longest == 10 * lap - 1 - last


def test_a_group_shaking_in_place_or_creeping_is_no_progress(n):
    """A carried group pressed against an obstacle: 2 cm back and forth every tick with a creep
    of 0.03 mm a tick (N = 6, n_max = 6, seed 7 moved 9 cm in 3,000 ticks this way)."""
    scene = Scene(n, m=1, threshold=1000)
    start = scene.objects.copy()
    for k in range(1, 1201):
        shake = start.copy()
        shake[0, 0] += 0.02 * (k % 2) + 0.00003 * k
        shake[0, 1] -= 0.015 * (k % 3 == 0)
        assert not scene.tick(None, objects=shake), k
    assert scene.detector.count == 1 and scene.detector.ticks == 1200


def test_runs_are_counted_whole_once_they_reach_the_threshold(n):
    k = 20
    scene = Scene(n, threshold=k)
    d = scene.detector
    distance = 50.0
    scene.tick(distance)  # run 1 (the first tick sets the best)

    def idle(ticks: int) -> None:
        for _ in range(ticks):
            assert not scene.tick(distance)

    def gain() -> None:
        nonlocal distance
        distance -= 0.5
        assert scene.tick(distance)

    idle(k - 2)  # a run of k - 1 ticks: not a stall
    gain()
    assert d.count == 0 and d.ticks == 0 and d.longest == k - 1
    idle(k + 5)  # a stall of k + 5 ticks
    assert d.stalled
    gain()
    assert not d.stalled and d.count == 1 and d.ticks == k + 5
    idle(k)  # exactly k ticks: a stall
    gain()
    idle(2 * k)  # still in force at the end
    assert d.stalled and d.run == 2 * k
    assert d.count == 3 and d.ticks == (k + 5) + k + 2 * k and d.longest == 2 * k


def test_robots_other_than_the_tracked_one_count_too():
    """Progress of any one robot is progress; the others may stand."""
    for n in (3, 40):
        robots = np.zeros((n, 2))
        goals = np.full((n, 2), 8.0)
        active = np.ones(n, dtype=bool)
        detector = StallDetector(n, np.zeros((0, 2)), np.zeros((0, 2)))
        detector.update(robots, goals, active, np.zeros((0, 2)))
        robots[n - 1] = (1.0, 1.0)  # only the last robot gets nearer (by sqrt(2) m)
        assert detector.update(robots, goals, active, np.zeros((0, 2)))
        assert not detector.update(robots, goals, active, np.zeros((0, 2)))


def test_distance_is_euclidean(n):
    """A move around the goal at constant distance is no progress."""
    scene = Scene(n)
    scene.tick(2.0)
    angle = 0.3
    scene.robots[0] = (GOAL[0] - 2.0 * math.cos(angle), GOAL[1] + 2.0 * math.sin(angle))
    assert not scene.detector.update(scene.robots, scene.goals, scene.active, scene.objects)


@pytest.mark.parametrize(
    "kwargs,match",
    [
        ({"threshold": 0}, "threshold must be an int >= 1"),
        ({"threshold": True}, "threshold must be an int >= 1"),
        ({"threshold": 2.5}, "threshold must be an int >= 1"),
        ({"robot_eps": 0.0}, "robot_eps must be a finite number > 0"),
        ({"robot_eps": math.nan}, "robot_eps must be a finite number > 0"),
        ({"object_eps": -1.0}, "object_eps must be a finite number > 0"),
        ({"object_eps": "1"}, "object_eps must be a finite number > 0"),
    ],
)
def test_bad_parameters_are_rejected(kwargs, match):
    with pytest.raises(ValueError, match=match):
        StallDetector(2, np.zeros((1, 2)), np.zeros((1, 2)), **kwargs)


def test_bad_object_positions_are_rejected():
    with pytest.raises(ValueError, match=r"object_positions must have shape \(M, 2\)"):
        StallDetector(2, np.zeros(3), np.zeros(3))
    with pytest.raises(ValueError, match="n_robots must be an int >= 1"):
        StallDetector(0, np.zeros((1, 2)), np.zeros((1, 2)))
    with pytest.raises(ValueError, match=r"object_destinations must have the shape .*\(2, 2\)"):
        StallDetector(2, np.zeros((2, 2)), np.zeros((1, 2)))


def test_object_progress_is_a_fifth_of_full_speed_travel_over_the_window():
    assert object_progress(OSTConfig()) == pytest.approx(0.2 * 0.5 * 0.1 * 50)
    assert object_progress(OSTConfig(carry_speed=0.1, dt=0.2)) == pytest.approx(0.2)


def test_a_group_rocking_against_an_obstacle_is_no_progress():
    """N = 6, n_max = 6, seed 7: object 2 rocked between x = 7.52 and 7.66 every ~10 ticks for
    thousands of ticks (0.14 m, under the default object_eps of 0.5 m)."""
    objects = np.array([[7.52, 14.90]])
    detector = StallDetector(
        1, objects, objects + 10.0, threshold=864, object_eps=object_progress(OSTConfig())
    )
    idle = np.zeros(1, dtype=bool)
    for k in range(3000):
        rock = objects + np.array([[0.14, 0.05]]) * (0.5 + 0.5 * math.sin(k * 2 * math.pi / 10))
        assert not detector.update(np.zeros((1, 2)), np.zeros((1, 2)), idle, rock)
    assert detector.count == 1 and detector.ticks == 3000
