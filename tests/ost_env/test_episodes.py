"""Whole episodes: the scripted protocols solve the task, deadlocks behave as the scripts say,
and the world's invariants hold on every tick."""

from __future__ import annotations

import numpy as np
import pytest
from scenes import twin_deadlock, two_incomplete_groups

from ost_env import ost_v0
from ost_env.world.physics import AT_ORIGIN, CARRIED, DELIVERED


def run(env, seed, check=None):
    env.reset(seed=seed)
    while env.agents:
        env.step({a: 0 for a in env.agents})
        if check is not None:
            check(env)
    return env.episode_record()


SETTLE = 1e-3
"""Metres a delivered object without holders may still move in one tick (see Invariants)."""


class Invariants:
    """Checks, after every step, the physical rules of the task."""

    def __init__(self, env):
        self.origin = None
        self.before = None
        self.ticks = 0

    def __call__(self, env):
        world = env.world
        if self.origin is None:
            self.origin = np.array([o.location for o in env.scene()])
        positions = world.object_positions.copy()
        before = self.before if self.before is not None else self.origin
        n = world.object_n
        holders = [world.holders(j) for j in range(world.n_objects)]
        for j in range(world.n_objects):
            status = world.object_status[j]
            moved = float(np.hypot(*(positions[j] - before[j])))
            # A delivered object is a dynamic body that has just lost its holders' joints: it may
            # settle by a solver residue (1e-5 m seen), never by more than SETTLE.
            settle = SETTLE if status == DELIVERED else 0.0
            if moved > settle:
                assert len(holders[j]) >= n[j], f"object {j} moved with {len(holders[j])} holders"
            assert status in (AT_ORIGIN, CARRIED, DELIVERED)
            if status == AT_ORIGIN:
                assert np.array_equal(positions[j], self.origin[j]), f"object {j} left its origin"
            if status == CARRIED:
                assert len(holders[j]) >= n[j]
            if status == DELIVERED:
                gap = np.hypot(*(positions[j] - world.object_destinations[j]))
                assert gap <= world.params.delivery_tolerance + 1e-9
        held = [world.holding(r) for r in range(world.n_robots)]
        assert sum(len(h) for h in holders) == sum(h is not None for h in held), "two groups"
        for r, obj in enumerate(held):
            if obj is not None:
                assert r in holders[obj]
        assert np.isfinite(world.robot_positions).all() and np.isfinite(positions).all()
        assert world.all_inside(), "something left the area"
        self.before = positions
        self.ticks += 1


@pytest.mark.parametrize(
    "config,seeds",
    [
        ({}, range(3)),
        ({"n_robots": 2, "n_max": 2, "n_objects": 5}, range(2)),
        ({"n_robots": 6, "n_objects": 10, "n_max": 3, "depots": True}, range(2)),
        ({"n_robots": 3, "n_objects": 6, "n_max": 3, "script": "hcp-literal"}, range(1)),
    ],
)
def test_invariants_hold_on_every_tick(config, seeds):
    env = ost_v0.parallel_env(**config)
    for seed in seeds:
        check = Invariants(env)
        record = run(env, seed, check)
        assert check.ticks == record["ticks"] > 0


def summarise(records):
    return {
        "episodes": len(records),
        "completed": sum(r["completed"] for r in records),
        "entered": sum(r["deadlocks_entered"] for r in records),
        "resolved": sum(r["deadlocks_resolved"] for r in records),
        "unresolved": sum(r["deadlocks_unresolved"] for r in records),
        "max_ticks": max(r["ticks"] for r in records),
    }


def check_default_scenario(seeds):
    env = ost_v0.parallel_env()  # N = 4, M = 8, n_max = 3
    records = [run(env, seed) for seed in seeds]
    summary = summarise(records)
    print(f"\nhcp, default scenario, seeds {seeds}: {summary}")
    assert summary["completed"] == len(records), summary
    assert all(r["delivered"] == r["n_objects"] == 8 for r in records)
    assert summary["unresolved"] == 0
    assert summary["resolved"] == summary["entered"]
    assert summary["max_ticks"] < env.max_cycles


def test_hcp_solves_default_scenario_on_ten_seeds():
    check_default_scenario(range(10))


@pytest.mark.slow
def test_hcp_solves_default_scenario_on_fifty_seeds():
    check_default_scenario(range(50))


def test_twin_deadlock_is_resolved_by_hcp():
    env = ost_v0.parallel_env(n_robots=2, objects=twin_deadlock(), max_cycles=4000)
    record = run(env, 0)
    assert record["completed"] and record["delivered"] == 2
    assert record["deadlocks_entered"] == 1 and record["deadlocks_resolved"] == 1
    assert record["deadlocks_unresolved"] == 0
    # resolved by the protocol's own deadlock handling: isblocked, then blocked, then a reply
    assert record["messages"]["isblocked"] >= 1 and record["messages"]["blocked"] >= 1
    assert record["deadlocked_ticks"] >= env.config.wait_timeout_ticks


def test_twin_deadlock_lasts_forever_without_deadlock_handling():
    env = ost_v0.parallel_env(
        n_robots=2, objects=twin_deadlock(), max_cycles=3000, script="hcp-no-deadlock-handling"
    )
    record = run(env, 0)
    assert not record["completed"] and record["delivered"] == 0
    assert record["deadlocks_entered"] == 1 and record["deadlocks_unresolved"] == 1
    assert record["deadlocked_ticks"] == 3000
    assert record["messages"] == {"help": 2}
    assert record["time_in_state"]["WAITING"] == 2 * 3000


def test_twin_deadlock_livelocks_under_literal_h14():
    """H14 as printed (~WAITING) lets the two BLOCKED robots answer each other notblocked: they
    go back to WAITING, time out again, and the deadlock is never declared."""
    env = ost_v0.parallel_env(
        n_robots=2, objects=twin_deadlock(), max_cycles=3000, script="hcp-literal"
    )
    record = run(env, 0)
    assert not record["completed"] and record["deadlocks_unresolved"] == 1
    assert record["deadlocked_ticks"] == 3000
    rounds = 3000 // (env.config.wait_timeout_ticks + 2)
    assert record["messages"]["isblocked"] == 2 * rounds
    assert record["messages"]["notblocked"] == 2 * rounds
    assert "blocked" not in record["messages"]


def test_incomplete_groups_are_resolved_by_hcp():
    """The helper waiting at robot 0's object does not answer isblocked under hcp, so both
    requesters block, the deadlock is declared and robot 1 joins robot 0's group."""
    env = ost_v0.parallel_env(n_robots=3, objects=two_incomplete_groups(), max_cycles=4000)
    record = run(env, 0)
    assert record["completed"] and record["delivered"] == 2
    assert record["deadlocks_entered"] == record["deadlocks_resolved"] == 1
    assert record["messages"]["blocked"] >= 1 and "notblocked" not in record["messages"]


def test_incomplete_groups_livelock_under_literal_h14():
    env = ost_v0.parallel_env(
        n_robots=3, objects=two_incomplete_groups(), max_cycles=4000, script="hcp-literal"
    )
    record = run(env, 0)
    assert not record["completed"] and record["deadlocks_unresolved"] == 1
    assert record["messages"]["notblocked"] >= 2 * record["messages"]["isblocked"] > 0
    assert "blocked" not in record["messages"]
