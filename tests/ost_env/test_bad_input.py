"""Bad input: invalid configs and invalid steps raise real exceptions and change nothing.

No PettingZoo checker tries bad input. A config error is a ValueError that names the key and the
valid values. A rejected step raises (ValueError / TypeError / RuntimeError, never an assert that
``python -O`` removes) before any state is touched: tick, robot positions, FSA states, messages in
flight and fired rules are the same afterwards, and the next valid step equals the step of a twin
env that never saw the bad call.
"""

from __future__ import annotations

import math
import subprocess
import sys
from dataclasses import fields
from typing import Any

import numpy as np
import pytest

from ost_env import OSTConfig, ost_v0
from ost_env.config import PRIORITY_RULES, RENDER_MODES

SHIPPED_SCRIPTS = ("hcp", "hcp-literal", "hcp-no-deadlock-handling")


# -- configuration -------------------------------------------------------------------------------
def config_error(**config: Any) -> str:
    with pytest.raises(ValueError) as info:
        ost_v0.parallel_env(**config)
    return str(info.value)


def test_unknown_key_lists_valid_keys() -> None:
    message = config_error(n_robots=2, bogus_key=1)
    assert "bogus_key" in message
    for f in fields(OSTConfig):
        if f.name != "extra":
            assert f.name in message, f.name
    with pytest.raises(ValueError, match="bogus_key"):
        OSTConfig.from_dict({"bogus_key": 1})


@pytest.mark.parametrize("value", [0, -1, 1.5, "2", True, None])
def test_n_robots_must_be_a_positive_int(value: Any) -> None:
    message = config_error(n_robots=value)
    assert "n_robots" in message and ">= 1" in message


def test_n_max_above_n_robots_needs_allow_unsolvable() -> None:
    message = config_error(n_robots=2, n_max=3)
    assert "n_robots" in message and "allow_unsolvable" in message
    message = config_error(n_robots=2, objects=[((5.0, 5.0), (15.0, 15.0), 3)])
    assert "allow_unsolvable" in message
    env = ost_v0.parallel_env(n_robots=2, n_max=3, n_objects=3, allow_unsolvable=True)
    env.reset(seed=0)
    for _ in range(5):
        observations, *_ = env.step({a: 0 for a in env.agents})
    assert all(env.observation_space(a).contains(o) for a, o in observations.items())
    ost_v0.parallel_env(n_robots=2, n_max=2)  # n_max == n_robots is solvable


def test_render_mode_must_be_known() -> None:
    for value in ("foo", "", "rgb"):
        message = config_error(render_mode=value)
        assert "render_mode" in message and all(m in message for m in RENDER_MODES)


@pytest.mark.parametrize("value", ["foo", "", None, 1])
def test_priority_must_be_known(value: Any) -> None:
    message = config_error(priority=value)
    assert "priority" in message and all(p in message for p in PRIORITY_RULES)


@pytest.mark.parametrize(("latency", "blocked"), [(1, 1), (1, 2), (3, 6), (3, 4)])
def test_blocked_timeout_must_exceed_round_trip(latency: int, blocked: int) -> None:
    message = config_error(latency=latency, blocked_timeout=blocked)
    assert "blocked_timeout" in message and "latency" in message
    assert str(2 * latency) in message


def test_blocked_timeout_just_above_round_trip_is_accepted() -> None:
    env = ost_v0.parallel_env(n_robots=2, n_max=2, latency=3, blocked_timeout=7)
    assert env.config.blocked_timeout_ticks == 7


@pytest.mark.parametrize(("latency", "wait"), [(1, 1), (1, 2), (3, 6), (3, 4), (10, 1)])
def test_wait_timeout_must_exceed_round_trip(latency: int, wait: int) -> None:
    # a shorter wait could time out before the answers to what was in flight when it began,
    # which the verifier's model leaves out (tests/ost_env/test_model_trace.py)
    message = config_error(latency=latency, wait_timeout=wait)
    assert "wait_timeout" in message and "latency" in message
    assert str(2 * latency) in message and f"got {wait}" in message


def test_the_default_wait_timeout_exceeds_a_long_round_trip() -> None:
    short = ost_v0.parallel_env(n_robots=2, n_max=2).config
    assert short.wait_timeout_ticks > 2  # 1.5 x the crossing: far above the round trip of 2
    long = ost_v0.parallel_env(n_robots=2, n_max=2, latency=10**6).config
    assert short.wait_timeout_ticks < 10**6 and long.wait_timeout_ticks == 2 * 10**6 + 1
    env = ost_v0.parallel_env(n_robots=2, n_max=2, latency=3, wait_timeout=7)
    assert env.config.wait_timeout_ticks == 7


@pytest.mark.parametrize("value", [0, -1, 1.5, True, "1"])
def test_latency_must_be_a_positive_int(value: Any) -> None:
    message = config_error(latency=value)
    assert "latency" in message and ">= 1" in message


@pytest.mark.parametrize(
    "objects",
    [
        "abc",
        5,
        [((1.0, 2.0), (3.0, 4.0))],
        [((1.0, 2.0), (3.0, 4.0), 0)],
        [((1.0, 2.0), (3.0, 4.0), 1.5)],
        [((1.0, 2.0), (3.0, 4.0), True)],
        [((1.0, 2.0, 3.0), (3.0, 4.0), 1)],
        [((math.nan, 2.0), (3.0, 4.0), 1)],
        [((1.0, 2.0), (math.inf, 4.0), 1)],
        [("ab", (3.0, 4.0), 1)],
        [((5.0, 5.0), (10.0, 10.0), 1), None],
    ],
    ids=[
        "str",
        "int",
        "pair",
        "n=0",
        "n=1.5",
        "n=True",
        "3d-location",
        "nan-location",
        "inf-destination",
        "str-location",
        "None-item",
    ],
)
def test_malformed_objects(objects: Any) -> None:
    message = config_error(n_robots=2, objects=objects)
    assert "objects" in message
    assert "location" in message or "triple" in message or "sequence" in message


def test_object_outside_the_area_rejected_by_the_config() -> None:
    """The constructor must reject it, naming ``objects`` (not reset(), as "object 0 ...")."""
    message = config_error(n_robots=2, objects=[((100.0, 2.0), (3.0, 4.0), 1)])
    assert "objects" in message and "area" in message


def test_destination_outside_the_area_rejected() -> None:
    """Today it is accepted, and the carried (kinematic) object leaves its blocked carrier at the
    wall and passes through it: delivered at about (49.7, 49.7), 42 m from the nearest robot."""
    message = config_error(n_robots=2, objects=[((5.0, 5.0), (50.0, 50.0), 1)])
    assert "objects" in message and "destination" in message


def test_unknown_script_names_the_shipped_ones() -> None:
    message = config_error(script="no-such-script")
    assert "script" in message and "no-such-script" in message
    assert all(name in message for name in SHIPPED_SCRIPTS)
    for value in ("", 3, None):
        assert "script" in config_error(script=value)


# -- steps ---------------------------------------------------------------------------------------
STEP_CONFIG: dict[str, Any] = {"n_robots": 2, "n_max": 2, "n_objects": 2, "record_trace": True}
SEED = 0
WARMUP = 136
"""At tick 136 of seed 0 robot 0 has just broadcast a help request: a message is in flight."""


def warmed_up() -> Any:
    env = ost_v0.parallel_env(**STEP_CONFIG)
    env.reset(seed=SEED)
    for _ in range(WARMUP):
        env.step({a: 0 for a in env.agents})
    return env


@pytest.fixture(scope="module")
def twin_next() -> dict[str, bytes]:
    """The observations a never-rejected twin returns on the step after the warm-up."""
    twin = warmed_up()
    observations, *_ = twin.step({a: 0 for a in twin.agents})
    return {a: o.tobytes() for a, o in observations.items()}


def snapshot(env: Any) -> tuple[Any, ...]:
    return (
        env.tick,
        env.world.robot_positions.copy(),
        env.world.object_positions.copy(),
        [r.state for r in env.robots],
        env.channel.in_flight,
        len(env.manager.engine.firings),
        list(env.agents),
        env.delivered,
    )


def assert_unchanged(before: tuple[Any, ...], after: tuple[Any, ...]) -> None:
    tick, robots, objects, states, flight, firings, agents, delivered = before
    assert after[0] == tick
    assert np.array_equal(after[1], robots)
    assert np.array_equal(after[2], objects)
    assert after[3] == states
    assert after[4] == flight
    assert after[5] == firings
    assert after[6] == agents
    assert after[7] == delivered


OK = {"robot_0": 0, "robot_1": 0}
BAD_STEPS: dict[str, tuple[Any, type[Exception], tuple[str, ...]]] = {
    "unknown-agent": ({**OK, "robot_9": 0}, ValueError, ("robot_9", "robot_0")),
    "int-agent-key": ({**OK, 0: 0}, ValueError, ("unknown",)),
    "mixed-type-unknown-keys": ({**OK, 0: 0, "robot_9": 0}, ValueError, ("unknown",)),
    "missing-agent": ({"robot_0": 0}, ValueError, ("robot_1",)),
    "empty": ({}, ValueError, ("robot_0", "robot_1")),
    "action-1": ({**OK, "robot_1": 1}, ValueError, ("robot_1", "Discrete(1)")),
    "action--1": ({**OK, "robot_1": -1}, ValueError, ("robot_1", "Discrete(1)")),
    "action-str": ({**OK, "robot_1": "a"}, ValueError, ("robot_1",)),
    "action-0.5": ({**OK, "robot_1": 0.5}, ValueError, ("robot_1",)),
    "action-0.0": ({**OK, "robot_1": 0.0}, ValueError, ("robot_1",)),
    "action-nan": ({**OK, "robot_1": math.nan}, ValueError, ("robot_1", "NaN")),
    "action-np-nan": ({**OK, "robot_1": np.float32("nan")}, ValueError, ("robot_1", "NaN")),
    "action-True": ({**OK, "robot_1": True}, ValueError, ("robot_1",)),
    "action-False": ({**OK, "robot_1": False}, ValueError, ("robot_1",)),
    "action-np-bool": ({**OK, "robot_1": np.bool_(False)}, ValueError, ("robot_1",)),
    "action-None": ({**OK, "robot_1": None}, ValueError, ("robot_1",)),
    "action-array-1d": ({**OK, "robot_1": np.array([0])}, ValueError, ("robot_1",)),
    "action-array-float": ({**OK, "robot_1": np.array(0.0)}, ValueError, ("robot_1",)),
    "action-huge-int": ({**OK, "robot_1": 2**70}, ValueError, ("robot_1",)),
    "bad-first-good-second": ({"robot_0": 1, "robot_1": 0}, ValueError, ("robot_0",)),
    "list": ([0, 0], TypeError, ("dict",)),
    "None": (None, TypeError, ("dict",)),
}


@pytest.mark.parametrize("case", list(BAD_STEPS))
def test_bad_step_raises_and_changes_nothing(case: str, twin_next: dict[str, bytes]) -> None:
    actions, error, words = BAD_STEPS[case]
    env = warmed_up()
    assert env.channel.in_flight, "the warm-up must leave a message in flight"
    before = snapshot(env)
    with pytest.raises(error) as info:
        env.step(actions)
    assert not isinstance(info.value, AssertionError)
    for word in words:
        assert word in str(info.value), (word, str(info.value))
    assert_unchanged(before, snapshot(env))
    observations, *_ = env.step(dict(OK))
    assert env.tick == WARMUP + 1
    assert {a: o.tobytes() for a, o in observations.items()} == twin_next


@pytest.mark.parametrize(
    "action", [np.int8(0), np.int64(0), np.uint64(0), np.array(0), np.array(0, dtype=np.uint8)]
)
def test_integer_like_zero_is_a_valid_action(action: Any, twin_next: dict[str, bytes]) -> None:
    env = warmed_up()
    observations, *_ = env.step({"robot_0": action, "robot_1": 0})
    assert {a: o.tobytes() for a, o in observations.items()} == twin_next


def test_step_and_state_before_reset() -> None:
    env = ost_v0.parallel_env(**STEP_CONFIG)
    with pytest.raises(RuntimeError, match="reset"):
        env.step(dict(OK))
    with pytest.raises(RuntimeError, match="reset"):
        env.step({})
    with pytest.raises(RuntimeError, match="reset"):
        env.state()
    env.reset(seed=SEED)
    env.step(dict(OK))
    assert env.tick == 1


def test_step_after_the_episode_ended() -> None:
    env = ost_v0.parallel_env(**{**STEP_CONFIG, "max_cycles": 3})
    env.reset(seed=SEED)
    for _ in range(3):
        env.step(dict(OK))
    assert env.agents == []
    before = snapshot(env)
    for actions in (dict(OK), {}, {"robot_0": 0}):
        with pytest.raises(RuntimeError, match="ended"):
            env.step(actions)
        assert_unchanged(before, snapshot(env))
    env.reset(seed=SEED)
    env.step(dict(OK))
    assert env.tick == 1


def test_ended_by_termination_then_step() -> None:
    env = ost_v0.parallel_env(n_robots=2, objects=[((5.0, 6.0), (8.0, 6.0), 1)])
    env.reset(seed=0)
    while env.agents:
        _, _, terminations, _, _ = env.step({a: 0 for a in env.agents})
    assert all(terminations.values())
    with pytest.raises(RuntimeError):
        env.step(dict(OK))


def test_rejections_survive_python_O() -> None:
    """Run under ``python -O``: a validation written as ``assert`` would vanish there."""
    code = """
import math, sys
from ost_env import ost_v0
print("optimize", sys.flags.optimize)
env = ost_v0.parallel_env(n_robots=2, n_max=2, n_objects=2, max_cycles=3)
def attempt(actions):
    try:
        env.step(actions)
    except Exception as exc:
        print(type(exc).__name__)
    else:
        print("ACCEPTED", env.tick)
attempt({"robot_0": 0, "robot_1": 0})
env.reset(seed=0)
attempt({"robot_0": 1, "robot_1": 0})
attempt({"robot_0": math.nan, "robot_1": 0})
attempt({"robot_0": True, "robot_1": 0})
attempt({"robot_0": 0, "robot_9": 0})
attempt({"robot_0": 0})
print("tick", env.tick)
for _ in range(3):
    env.step({"robot_0": 0, "robot_1": 0})
attempt({"robot_0": 0, "robot_1": 0})
try:
    ost_v0.parallel_env(n_robots=0)
except Exception as exc:
    print(type(exc).__name__)
"""
    result = subprocess.run(
        [sys.executable, "-O", "-c", code], capture_output=True, text=True, timeout=120, check=False
    )
    assert result.returncode == 0, result.stderr
    assert result.stdout.split("\n")[:-1] == [
        "optimize 1",
        "RuntimeError",
        "ValueError",
        "ValueError",
        "ValueError",
        "ValueError",
        "ValueError",
        "tick 0",
        "RuntimeError",
        "ValueError",
    ]
