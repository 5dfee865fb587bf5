"""Issue 12 item 6: every step of real env episodes is a step of the verifier's model
(``ost_env.model_trace``): each robot's messages, conditions and sensed objects, and the
world's arrivals, finished sweeps and deliveries between them. A departure would be a behaviour
of the env that a verdict says nothing about; the narrower models below show the check finds
one."""

from __future__ import annotations

import pytest
from scenes import twin_deadlock, two_incomplete_groups

from ost_env.env import OSTParallelEnv
from ost_env.model_trace import Conformance, ModelTrace, play
from protocols import load
from protocols.strategies import OfferHelp
from protocols.verify.model import System
from protocols.verify.timed import TimedSystem


def _checked_all(result: Conformance, *kinds: str) -> None:
    for kind in kinds:
        assert result.checked.get(kind, 0) > 0, (kind, result.checked)


def _report(result: Conformance) -> str:
    return "\n".join(d.describe() for d in result.departures)


def test_a_default_episode_is_a_run_of_the_model():
    result = play(OSTParallelEnv(), seed=0)
    assert result.count == 0, _report(result)
    _checked_all(result, "world", "messages", "sensed", "C-delivered", "C-partners-arrived")


def test_replies_taken_together_are_a_run_of_the_model():
    # default seed 76, tick 1519: robot 0 takes three replies of one tick in one decision,
    # one of them from robot 3, which had said it is blocked. The engine once left such a
    # message unlearned (robot 0 kept robot 3 as blocked), which no order of single
    # deliveries does: the check caught it
    result = play(OSTParallelEnv(), seed=76)
    assert result.count == 0, _report(result)


def test_the_twin_deadlock_and_its_resolution_are_a_run_of_the_model():
    env = OSTParallelEnv(n_robots=2, objects=twin_deadlock(), max_cycles=4000, record_trace=True)
    result = play(env, seed=0)
    assert env.delivered == 2  # resolved: both timeouts fired, then both objects carried
    assert result.count == 0, _report(result)
    assert result.checked["C-wait-timeout"] == 2 and result.checked["C-blocked-timeout"] == 2
    # robot 1 gives its object up (H18) and, back where it left its sweep, senses it again in
    # the tick it arrives: the model's given-up object (no sweep finished past it)
    mine = [f for f in env.manager.engine.firings if f.robot == 1]
    rules = [f.rule for f in mine]
    assert "H18" in rules
    after = mine[rules.index("H18") :]
    resumed = next(f for f in after if f.rule == "X8")
    found = next(f for f in after if f.event == "D-large-object")
    assert found.tick == resumed.tick and found.rule == "H1"


@pytest.mark.parametrize(
    ("script", "replier"),
    [("tests/verify/fixtures/hcp-no-late-reject.ost", "S-REPLY"), ("hcp", "SEARCHING")],
)
def test_a_replay_in_a_counterexamples_message_order_is_a_run_of_the_model(script, replier):
    """The late-reply counterexample played with its message schedule (robot 1's reply held
    back until robot 0 carries): still a run of the model, held copies read as in flight."""
    import json
    from pathlib import Path

    from ost_env.message_schedule import MessageSchedule
    from ost_env.replay import scene_objects

    root = Path(__file__).resolve().parents[2]
    lines = (root / "tests/verify/fixtures/hcp-no-late-reject-unanswered.jsonl").read_text()
    records = [json.loads(line) for line in lines.splitlines()]
    objects = scene_objects(3, [0], [2])
    env = OSTParallelEnv(
        script=str(root / script) if script.endswith(".ost") else script,
        n_robots=3,
        objects=objects,
        max_cycles=1500,
        record_trace=True,
    )
    env.reset(seed=0)
    MessageSchedule.from_records(records).attach(env)
    watch = ModelTrace(env)
    held = 0
    while env.agents:
        env.step({a: 0 for a in env.agents})
        held = max(held, len(env.channel.held))
    assert held == 1  # robot 1's reply waited
    assert env.robots[1].state.name == replier
    assert watch.result.count == 0, _report(watch.result)
    _checked_all(watch.result, "messages", "sensed", "C-partners-arrived", "C-group-complete")


class _NothingInFlight(System):
    """The model as it was: a timeout only when no message at all is in flight."""

    def _holds(self, key, infos, r, name):  # type: ignore[no-untyped-def]
        if name in ("wait-timeout", "blocked-timeout"):
            return None if not key[4] else False
        return super()._holds(key, infos, r, name)


def test_timeouts_with_messages_in_flight_are_needed():
    # both robots time out in one tick: robot 1's timeout fires with robot 0's isblocked on its
    # way, which a model allowing timeouts only when nothing is in flight leaves out
    env = OSTParallelEnv(n_robots=2, objects=twin_deadlock(), max_cycles=4000)
    result = play(env, 0, _NothingInFlight(load("hcp"), 2, approach_failures=True))
    assert result.count >= 1
    first = result.departures[0]
    assert first.what == "C-wait-timeout" and first.robot == 1 and first.tick == 850


def test_the_shortest_wait_the_env_accepts_is_a_run_of_the_model():
    # latency 3: a wait of 7 ticks (the shortest the config accepts: above the round trip) is
    # a run of the model; one of 3 times out while robot 0's help request, in flight when its
    # wait began, has not yet reached robot 1 (robot 1 takes it later in that tick), which the
    # model's timer barrier excludes
    def episode(wait: int) -> Conformance:
        env = OSTParallelEnv(
            n_robots=2, objects=twin_deadlock(), max_cycles=600, latency=3, wait_timeout=7
        )
        env.reset(seed=0)
        env.cooperation.wait_ticks = wait
        trace = ModelTrace(env)
        while env.agents:
            env.step({a: 0 for a in env.agents})
        return trace.finish()

    accepted = episode(7)
    assert accepted.count == 0, _report(accepted)
    assert accepted.checked["C-wait-timeout"] >= 2
    shorter = episode(3)
    assert shorter.count >= 1
    assert shorter.departures[0].what == "C-wait-timeout"
    with pytest.raises(ValueError, match="wait_timeout must exceed the message round trip"):
        OSTParallelEnv(n_robots=2, objects=twin_deadlock(), latency=3, wait_timeout=6)


class _OwnSubareaOnly(System):
    """A sweeping robot senses only the objects of its own subarea."""

    def world_ops(self, key, infos):  # type: ignore[no-untyped-def]
        ops = super().world_ops(key, infos)
        return [op for op in ops if op[2][0] != "sense" or key[0][op[2][2]] == op[1]]


def test_sensing_across_a_subarea_border_is_needed():
    env = OSTParallelEnv()
    result = play(env, 0, _OwnSubareaOnly(load("hcp"), 4, approach_failures=True))
    assert [(d.tick, d.robot, d.what) for d in result.departures][:1] == [(509, 2, "sensed o2")]


def test_a_nearest_first_choice_is_needed(monkeypatch):
    # without the alternatives of M-offer-help the model breaks distance ties by robot index:
    # robot 1 answers robot 0's request, the env's robot 1 answers the nearer one, robot 2's
    monkeypatch.delattr(OfferHelp, "alternatives")
    result = play(OSTParallelEnv(), seed=5)
    assert (322, 1, "C-delivered") in [(d.tick, d.robot, d.what) for d in result.departures]


def test_model_trace_refuses_what_it_does_not_model():
    env = OSTParallelEnv(priority="object-size")
    env.reset(seed=0)
    with pytest.raises(ValueError, match="'index' priority only"):
        ModelTrace(env)
    env = OSTParallelEnv()
    env.reset(seed=0)
    env.step({a: 0 for a in env.agents})
    with pytest.raises(ValueError, match="right after reset"):
        ModelTrace(env)


@pytest.mark.slow
@pytest.mark.parametrize(
    ("script", "robots", "objects", "n_max", "seeds"),
    [
        ("hcp", 4, 8, 3, range(40)),
        ("hcp", 3, 3, 3, range(20)),
        ("hcp", 2, 2, 2, range(20)),
        ("hcp", 4, 4, 4, range(10)),
        ("hcp-literal", 4, 8, 3, range(10)),
    ],
)
def test_recorded_episodes_are_runs_of_the_model(script, robots, objects, n_max, seeds):
    total: dict[str, int] = {}
    for seed in seeds:
        env = OSTParallelEnv(script=script, n_robots=robots, n_objects=objects, n_max=n_max)
        result = play(env, seed)
        assert result.count == 0, f"seed {seed}:\n" + _report(result)
        for k, v in result.checked.items():
            total[k] = total.get(k, 0) + v
    _checked_all(Conformance(total), "world", "messages", "sensed")


@pytest.mark.slow
def test_deadlock_scenes_are_runs_of_the_model():
    for script in ("hcp", "hcp-literal", "hcp-no-deadlock-handling"):
        for robots, objects in ((2, twin_deadlock()), (3, two_incomplete_groups())):
            env = OSTParallelEnv(script=script, n_robots=robots, objects=objects, max_cycles=4000)
            result = play(env, 0)
            assert result.count == 0, f"{script} N={robots}:\n" + _report(result)


def _any_timing(env: OSTParallelEnv, latency: int = 1) -> TimedSystem:
    return TimedSystem(
        env.script, env.config.n_robots, approach_failures=True, latency=latency, any_timing=True
    )


@pytest.mark.parametrize("timeouts", [{}, {"wait_timeout": 3, "blocked_timeout": 3}])
def test_the_twin_deadlock_is_a_run_of_the_any_timing_model(timeouts):
    # the timed model with every timing at once, one model tick per env tick: each message
    # delivered at its latency, each robot's messages before its conditions, one condition a
    # tick, and the timeouts (the env's default wait of 849 ticks, or the least it accepts,
    # 2 x latency + 1, with which robots time out again and again) where the model allows
    env = OSTParallelEnv(n_robots=2, objects=twin_deadlock(), max_cycles=4000, **timeouts)
    result = play(env, 0, _any_timing(env))
    assert result.count == 0, _report(result)
    assert result.checked["tick"] >= 900 and result.checked["C-blocked-timeout"] == 2
    assert result.checked["C-wait-timeout"] >= (20 if timeouts else 2)
    assert env.delivered == 2


def test_a_default_episode_is_a_run_of_the_any_timing_model():
    env = OSTParallelEnv()
    result = play(env, 0, _any_timing(env))
    assert result.count == 0, _report(result)
    _checked_all(result, "tick", "world", "messages", "sensed", "C-partners-arrived")


def test_a_narrower_timing_departs_from_the_env():
    # journeys within 2 ticks (the exact timing's default): the env's take longer
    env = OSTParallelEnv()
    system = TimedSystem(env.script, env.config.n_robots, approach_failures=True)
    result = play(env, 0, system)
    assert result.count > 0 and result.departures[0].what == "tick"
    # timeouts from 2 x latency + 2 on: the env's shortest wait, 2 x latency + 1, fires first
    env = OSTParallelEnv(n_robots=2, objects=twin_deadlock(), max_cycles=1200, wait_timeout=3)
    late = _any_timing(env)
    late.timeouts = {"wait-timeout": 4, "blocked-timeout": 4}
    late.cap = 4
    result = play(env, 0, late)
    assert result.count > 0 and result.departures[0].what == "C-wait-timeout"
    # a latency the env does not have: its messages arrive a tick early
    env = OSTParallelEnv()
    result = play(env, 0, _any_timing(env, latency=2))
    assert result.count > 0


@pytest.mark.slow
@pytest.mark.parametrize(
    ("script", "robots", "objects", "n_max", "seeds", "timeouts"),
    [
        ("hcp", 4, 8, 3, range(20), {}),
        ("hcp", 3, 3, 3, range(20), {"wait_timeout": 3, "blocked_timeout": 3}),
        ("hcp", 4, 4, 4, range(10), {"wait_timeout": 3, "blocked_timeout": 3}),
        ("hcp", 2, 2, 2, range(20), {"wait_timeout": 5, "blocked_timeout": 4}),
        ("hcp-literal", 3, 3, 2, range(10), {"wait_timeout": 3, "blocked_timeout": 3}),
    ],
)
def test_recorded_episodes_are_runs_of_the_any_timing_model(
    script, robots, objects, n_max, seeds, timeouts
):
    total: dict[str, int] = {}
    for seed in seeds:
        env = OSTParallelEnv(
            script=script, n_robots=robots, n_objects=objects, n_max=n_max, **timeouts
        )
        result = play(env, seed, _any_timing(env))
        assert result.count == 0, f"seed {seed}:\n" + _report(result)
        for k, v in result.checked.items():
            total[k] = total.get(k, 0) + v
    _checked_all(Conformance(total), "tick", "world", "messages", "sensed")
    if timeouts:
        _checked_all(Conformance(total), "C-wait-timeout")
