"""Whole episodes: the scripted protocols solve the task, deadlocks behave as the scripts say,
and the world's invariants (:mod:`ost_env.invariants`) hold on every tick."""

from __future__ import annotations

import pytest
from scenes import twin_deadlock, two_incomplete_groups

from ost_env import ost_v0
from ost_env.invariants import run_checked


def run(env, seed):
    env.reset(seed=seed)
    while env.agents:
        env.step({a: 0 for a in env.agents})
    return env.episode_record()


@pytest.mark.parametrize(
    "config,seeds",
    [
        ({}, range(3)),
        ({"n_robots": 2, "n_max": 2, "n_objects": 5}, range(2)),
        pytest.param(
            {"n_robots": 6, "n_objects": 10, "n_max": 3, "depots": True},
            range(2),
            # Seed 1, tick 872: holder 5 of carried object 0 strays 12.68 mm from its place
            # (grip tolerance 12.5 mm); tests/ost_env/physical.py on main measured the same.
            marks=pytest.mark.xfail(strict=True, reason="grip drift, seed 1 tick 872"),
        ),
        ({"n_robots": 3, "n_objects": 6, "n_max": 3, "script": "hcp-literal"}, range(1)),
    ],
)
def test_invariants_hold_on_every_tick(config, seeds):
    env = ost_v0.parallel_env(**config)
    for seed in seeds:
        record, check = run_checked(env, seed)
        assert check.violations() == []
        assert check.tick == record["ticks"] > 0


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
