"""The evaluation runner: same episodes for every controller, deterministic records, metrics
that agree with the oracle's own counts."""

from __future__ import annotations

from collections import Counter
from types import SimpleNamespace

import pytest
from bench_helpers import tiny

from baselines.controllers import GreedyController, RandomController, ScriptController
from baselines.episode_metrics import Monitor, status_of
from baselines.runner import Scene, evaluate

PAIR = Scene(
    "pair",
    {
        "n_robots": 2,
        "n_objects": 4,
        "n_max": 2,
        "area_width": 8.0,
        "area_height": 8.0,
        "max_cycles": 1500,
    },
    "pair",
)


def test_scene_rejects_controller_settings_and_bad_fields():
    with pytest.raises(ValueError, match="belong to the controller"):
        Scene("s", {"script": "hcp"})
    with pytest.raises(ValueError, match="n_robots"):
        Scene("s", {"n_robots": 0})
    with pytest.raises(ValueError, match="unknown config keys"):
        Scene("s", {"robots": 2})
    with pytest.raises(ValueError, match="scene name"):
        Scene("a/b", {})


def test_records_are_deterministic_and_every_controller_plays_the_same_scene():
    controllers = [ScriptController("hcp"), RandomController(), GreedyController()]
    first = evaluate(controllers, [tiny()], seeds=[0, 1])
    again = evaluate(controllers, [tiny()], seeds=[0, 1])
    assert first == again
    assert [(r["controller"], r["seed"]) for r in first] == [
        (c, s) for s in (0, 1) for c in ("hcp", "random", "greedy")
    ]
    for r in first:
        assert r["status"] in ("completed", "truncated", "deadlock"), r["error"]
        assert r["config"]["n_robots"] == 2 and r["config"]["step_mode"] == "tick"
    by_name = {r["controller"]: r for r in first if r["seed"] == 0}
    assert by_name["random"]["config"]["learned_modules"] == {"cooperation": [0, 1]}
    assert by_name["greedy"]["config"]["learned_modules"] == {"search": [0, 1]}
    assert by_name["hcp"]["metrics"]["decisions"] == 0
    assert by_name["greedy"]["metrics"]["decisions"] > 0


def test_random_policy_depends_on_the_seed_only():
    a = evaluate([RandomController()], [tiny()], seeds=[3])[0]
    b = evaluate([RandomController()], [tiny(), tiny("other")], seeds=[3])[0]
    assert a == b


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_greedy_solves_the_tiny_scene(seed):
    record = evaluate([GreedyController()], [tiny(max_cycles=2000)], seeds=[seed])[0]
    assert record["status"] == "completed"
    assert record["metrics"]["delivered"] == 2


def test_deadlock_timeline_agrees_with_the_oracle_counts():
    """Pair seed 100: both robots find an object needing two; hcp resolves the deadlock (and
    declares it with blocked broadcasts), the script without handling never does."""
    hcp, bare = evaluate(
        [ScriptController("hcp"), ScriptController("hcp-no-deadlock-handling")], [PAIR], [100]
    )
    for r in (hcp, bare):
        m = r["metrics"]
        assert m["deadlocks_entered"] >= 1
        ongoing = m["deadlocked_ticks"] - sum(m["resolution_ticks"])
        # the oracle's own tick counter = resolved durations + the one still in force
        assert len(m["resolution_ticks"]) == m["deadlocks_resolved"]
        assert (ongoing > 0) == bool(m["deadlocks_unresolved"])
        assert m["deadlocks_declared"] + m["deadlocks_undeclared"] == m["deadlocks_entered"]
    assert hcp["status"] == "completed" and hcp["metrics"]["deadlocks_unresolved"] == 0
    assert hcp["metrics"]["deadlocks_declared"] == hcp["metrics"]["deadlocks_entered"]
    assert hcp["metrics"]["blocked_broadcasts"] > 0 and hcp["metrics"]["deadlock_messages"] > 0
    assert bare["status"] == "deadlock"
    assert bare["metrics"]["deadlocks_undeclared"] == bare["metrics"]["deadlocks_entered"]
    assert bare["metrics"]["blocked_broadcasts"] == 0 == bare["metrics"]["deadlock_messages"]
    assert bare["metrics"]["ticks"] == 1500


class FakeEnv:
    """Only what Monitor reads: a tick, the channel's counts and the oracle's two flags."""

    def __init__(self) -> None:
        self.tick = 0
        self.channel = SimpleNamespace(sent_by_kind=Counter())
        self.oracle = SimpleNamespace(verdict=False, deadlocked=False)
        self.config = SimpleNamespace(dt=0.5, n_robots=2)

    def run(self, monitor: Monitor, timeline: list[tuple[bool, bool, int]]) -> None:
        for verdict, deadlocked, blocked in timeline:
            self.tick += 1
            self.oracle.verdict, self.oracle.deadlocked = verdict, deadlocked
            self.channel.sent_by_kind["blocked"] += blocked
            monitor.tick()


def test_monitor_counts_false_detections_and_undeclared_deadlocks():
    env = FakeEnv()
    monitor = Monitor(env)
    env.run(
        monitor,
        [
            (False, False, 1),  # 1: blocked while no verdict: a false detection
            (True, False, 0),  # 2: verdict begins
            (True, True, 0),  # 3: confirmed (counted from tick 2)
            (True, True, 2),  # 4: declared
            (False, False, 0),  # 5: resolved after 3 ticks
            (True, False, 0),  # 6: a verdict that is never declared
            (True, True, 0),  # 7
            (False, False, 0),  # 8: resolved after 2 ticks
            (True, False, 0),  # 9
            (True, True, 0),  # 10: still in force at the end
        ],
    )
    record = {
        "completed": False,
        "seconds": 5.0,
        "ticks": 10,
        "delivered": 0,
        "n_objects": 1,
        "deadlocks_entered": 3,
        "deadlocks_resolved": 2,
        "deadlocks_unresolved": 1,
        "deadlocked_ticks": 7,
        "deadlocks_transient": 0,
        "messages": {"blocked": 3},
        "messages_total": 3,
        "stalls": 0,
        "stalled_ticks": 0,
        "script": "x",
        "time_in_state": {"WAITING": 4, "BLOCKED": 2},
    }
    m = monitor.metrics(record, decisions=0)
    assert m["false_detections"] == 1
    assert m["resolution_ticks"] == [3, 2]
    assert (m["deadlocks_declared"], m["deadlocks_undeclared"]) == (1, 2)
    assert m["waiting_seconds_per_robot"] == pytest.approx((4 + 2) * 0.5 / 2)
    assert status_of(m) == "deadlock"
    assert m["completion_seconds"] is None
