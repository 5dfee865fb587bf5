"""Whole episodes: the scripted protocols solve the task, deadlocks behave as the scripts say,
and the world's invariants (:mod:`ost_env.invariants`) hold on every tick."""

from __future__ import annotations

import numpy as np
import pytest
from scenes import owner_on_its_way, twin_deadlock, two_incomplete_groups

from ost_env import ost_v0
from ost_env.invariants import run_checked
from protocols.loader import shipped_dir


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
        ({"n_robots": 6, "n_objects": 10, "n_max": 3, "depots": True}, range(2)),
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


def test_a_helper_on_its_way_answers_isblocked():
    """N = 3, each object beside its finder (o0 n = 1 for robot 0, o1 and o2 n = 2 for robots 1
    and 2): robot 0 delivers o0 and goes to help robot 1; robot 2, whom nobody can help yet,
    times out. Robot 0 answers its isblocked on the way (X18), checked from the positions:
    it is not at o1 when it answers. So robot 2 waits again instead of declaring a deadlock
    (it did, at tick 463, while robot 0 was HELPING, before X18)."""
    from ost_env.replay import scene_objects

    env = ost_v0.parallel_env(
        n_robots=3,
        objects=scene_objects(3, [0, 1, 2], [1, 2, 2]),
        wait_timeout=450,
        record_trace=True,
        max_cycles=3000,
    )
    env.reset(seed=0)
    world, firings = env.world, env.manager.engine.firings
    answers = []
    while env.agents:
        before, positions = len(firings), world.robot_positions.copy()
        env.step({a: 0 for a in env.agents})
        for f in firings[before:]:
            if f.rule == "X18":
                job = env.robots[f.robot].memory.job
                assert job is not None
                gap = np.hypot(*(positions[f.robot] - world.object_positions[job.object_id]))
                gap -= world.params.robot_radius + world.object_radii[job.object_id]
                away = bool(gap > world.params.grasp_margin)
                answers.append((f.tick, f.robot, job.object_id, away))
    assert answers == [(452, 0, 1, True)]
    rules = [f.rule for f in firings]
    assert "H16" not in rules and rules.count("H15") == 1
    assert env.episode_record()["completed"]


def _timeouts_and_answers(script: str) -> tuple[list[tuple[int, int, str, bool]], bool, int]:
    """The owner-on-its-way scene at a 7-tick wait: each H13 and X19 firing (tick, robot,
    rule, whether the robot had reached its object before that tick), whether the episode
    completed, and the model's departures (ModelTrace)."""
    from ost_env.model_trace import ModelTrace

    env = ost_v0.parallel_env(
        n_robots=2,
        objects=owner_on_its_way(),
        wait_timeout=7,
        record_trace=True,
        max_cycles=3000,
        script=script,
    )
    env.reset(seed=0)
    watch = ModelTrace(env)
    firings, seen = env.manager.engine.firings, []
    while env.agents:
        before = len(firings)
        reached = [env.motion.job_reached(r) for r in range(2)]
        env.step({a: 0 for a in env.agents})
        seen += [
            (f.tick, f.robot, f.rule, reached[f.robot])
            for f in firings[before:]
            if f.rule in ("H13", "X19")
        ]
    return seen, bool(env.episode_record()["completed"]), watch.finish().count


def test_an_owner_on_its_way_neither_times_out_nor_stays_silent(tmp_path):
    """Journeys longer than the wait: robot 1 senses o1 1.4 m away and needs about ten ticks
    to reach it, the wait is 7. It does not time out before it stands at o1 (H13 reads the
    guard waiting-at-job), and it answers robot 0's isblocked on its way (X19): it is not
    deadlocked, it is travelling. The rules without them (H13 unguarded, no X19) time robot 1
    out on its way, where its deadlock handling declares a deadlock that is not there yet."""
    seen, completed, departures = _timeouts_and_answers("hcp")
    assert completed and departures == 0
    assert all(reached for _, _, rule, reached in seen if rule == "H13")
    answers = [(tick, robot) for tick, robot, rule, reached in seen if rule == "X19"]
    assert answers and all(not r for _, _, rule, r in seen if rule == "X19")
    assert answers[0][1] == 1
    text = (shipped_dir() / "hcp.ost").read_text()
    x19 = "  X19: (WAITING, R-isblocked, S-notblocked, -) if not-waiting-at-job\n"
    h13 = "BLOCKED) if waiting-at-job\n"
    assert x19 in text and h13 in text
    without = tmp_path / "hcp-without-x19.ost"
    without.write_text(text.replace(x19, "").replace(h13, "BLOCKED)\n"))
    seen, _, _ = _timeouts_and_answers(str(without))
    assert (8, 1, "H13", False) in seen  # robot 1 times out before it has reached o1
