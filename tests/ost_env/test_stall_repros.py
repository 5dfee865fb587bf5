"""The repros of issue 8 classified by the stall detector and the deadlock oracle, in episodes.

A stall is a standstill the protocol's timeouts do not end (ost_env.stalls); a deadlock counts
only once it outlasts the messages in flight (ost_env.oracle).
"""

from __future__ import annotations

import pytest
from scenes import twin_deadlock

from ost_env import ost_v0
from ost_env.invariants import watch
from ost_env.stalls import stall_threshold


def run(env, seed):
    env.reset(seed=seed)
    while env.agents:
        env.step({a: 0 for a in env.agents})
    return env.episode_record()


def test_the_wedged_helper_repro_is_no_longer_a_stall():
    """Default scene, seed 6094: a helper wedged short of its fixed place while its group counted
    as complete, the owner cycling WAITING -> BLOCKED -> WAITING until truncation (1 stall of
    9,261 ticks, 1 of 8 delivered, no deadlock). Places are now chosen by what is reachable
    (ost_env.modules.approach); seed 5260, the other repro, completes since rigid carrying."""
    env = ost_v0.parallel_env()
    record = run(env, 6094)
    assert record["completed"] and record["ticks"] < env.max_cycles
    assert record["stalls"] == record["stalled_ticks"] == 0
    assert record["deadlocks_entered"] == record["deadlocks_unresolved"] == 0
    assert not env.stall_detector.stalled


# The N = 8, n_max = 8, seed 5580 episode whose tick-865 verdict had rejects in flight no longer
# reaches that state since the approach places changed its trajectory; the persistence rule it
# showed is tested on constructed verdict sequences in test_oracle.py.


def test_a_clean_episode_has_no_stall():
    env = ost_v0.parallel_env()
    record = run(env, 0)
    assert record["completed"]
    assert record["stalls"] == record["stalled_ticks"] == 0
    assert record["longest_no_progress_ticks"] < 50  # progress every few ticks


def test_an_unresolved_deadlock_is_also_a_stall():
    env = ost_v0.parallel_env(
        n_robots=2, objects=twin_deadlock(), max_cycles=3000, script="hcp-no-deadlock-handling"
    )
    record = run(env, 0)
    assert record["deadlocks_entered"] == record["deadlocks_unresolved"] == 1
    assert record["deadlocked_ticks"] == 3000
    assert record["stalls"] == 1 and env.stall_detector.stalled
    # The two robots reach their places within a few seconds; still from then on.
    assert 3000 - 100 < record["stalled_ticks"] == record["longest_no_progress_ticks"] < 3000


def test_a_deadlock_the_timeouts_resolve_is_not_a_stall():
    """hcp resolves the twin deadlock after its wait and blocked timeouts: the world stands still
    for less than the threshold, then a robot gives up its place and moves."""
    env = ost_v0.parallel_env(n_robots=2, objects=twin_deadlock(), max_cycles=4000)
    record = run(env, 0)
    assert record["completed"] and record["deadlocks_entered"] == record["deadlocks_resolved"] == 1
    assert record["stalls"] == 0
    still = record["longest_no_progress_ticks"]
    assert env.config.wait_timeout_ticks - 100 < still < stall_threshold(env.config)


def test_a_two_robot_group_carries_in_line_and_no_longer_circles():
    """N = 2, M = 4, n_max = 2 in 8 m x 8 m, seed 258: both robots carried object 0 round and
    round the resting objects until truncation (its two holders stood side by side across its
    way, wider than every gap towards its destination; the detector counted one stall of
    9,916 ticks). They now stand in line with its way (ost_env.modules.approach)."""
    env = ost_v0.parallel_env(n_robots=2, n_objects=4, n_max=2, area_width=8.0, area_height=8.0)
    record = run(env, 258)
    assert record["completed"] and record["stalls"] == 0


def test_two_groups_no_longer_circle_each_other():
    """N = 3, M = 12, n_max = 3 in 10 m x 10 m, seed 10: two one-robot groups bound for nearby
    destinations each followed the other's boundary, circling each other from tick ~1,700 to
    truncation (1 stall). The group of the lower id now gives way (ost_env.world.steering)."""
    env = ost_v0.parallel_env(n_robots=3, n_objects=12, n_max=3, area_width=10.0, area_height=10.0)
    record = run(env, 10)
    assert record["completed"] and record["stalls"] == 0


@pytest.mark.slow
@pytest.mark.parametrize(
    ("n", "seed"),
    [
        # A group of four, blocked by a passing group near its destination, followed that
        # group's boundary to two resting objects and circled them (7,746 ticks, 5 of 8
        # delivered at truncation); tests/ost_env/test_steering.py replays it.
        (5, 111),
        # A one-robot group whose destination lay under a group of four by the left wall, the
        # two following each other's boundaries (completed in 4,201 ticks after a stall of
        # 1,146); test_steering.py replays it.
        (5, 15),
        # A group of four whose only way to its corner was a corridor 9 cm wider than itself
        # (7,885 ticks, 5 of 8 delivered); test_rigid_carrying.py builds the corridor.
        (7, 92),
    ],
)
def test_the_stress_grid_stalls_complete_without_a_stall(n: int, seed: int) -> None:
    """The three stalls of the 1,000-episode stress grid at commit beee7db (N = n, M = 8,
    n_max = n, hcp, all actions 0), each tick checked against the world's invariants."""
    env = ost_v0.parallel_env(n_robots=n, n_max=n)
    env.reset(seed=seed)
    check = watch(env.world)
    while env.agents:
        env.step({a: 0 for a in env.agents})
    record = env.episode_record()
    assert record["completed"] and record["delivered"] == 8
    assert record["stalls"] == record["stalled_ticks"] == 0
    assert record["deadlocks_unresolved"] == 0
    assert check.violations() == []
