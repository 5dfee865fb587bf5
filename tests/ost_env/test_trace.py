"""The event trace: every fired rule and every message, exported as JSON Lines."""

from __future__ import annotations

import json

import pytest

from ost_env import ost_v0
from ost_env.trace import read_jsonl, write_jsonl


def play(seed: int, ticks: int, **config):
    env = ost_v0.parallel_env(record_trace=True, **config)
    env.reset(seed=seed)
    for _ in range(ticks):
        if not env.agents:
            break
        env.step({a: 0 for a in env.agents})
    return env


def test_trace_holds_every_rule_and_message(tmp_path):
    env = play(1, 400)
    records = env.trace()
    header, body = records[0], records[1:]
    assert header["type"] == "header" and header["seed"] == 1 and header["ticks"] == 400
    assert header["config"]["script"] == "hcp"
    rules = [r for r in body if r["type"] == "rule"]
    messages = [r for r in body if r["type"] == "message"]
    assert len(rules) == len(env.manager.engine.firings) > 0
    assert len(messages) == sum(env.channel.sent_by_kind.values()) > 0
    ticks = [r["tick"] for r in body]
    assert ticks == sorted(ticks)
    # each help message follows the H1 firing that sent it, in the same tick
    for m in (m for m in messages if m["kind"] == "help"):
        assert any(
            r["tick"] == m["tick"] and r["rule"] == "H1" and r["robot"] == m["sender"]
            for r in rules
        )
    path = write_jsonl(env, tmp_path / "trace.jsonl")
    assert read_jsonl(path) == json.loads(json.dumps(records))
    assert [p.name for p in tmp_path.iterdir()] == ["trace.jsonl"]  # no temp file left


def test_same_config_and_seed_replay_the_same_trace():
    first = play(2, 300, n_robots=3, n_max=2, n_objects=4).trace()
    again = play(2, 300, n_robots=3, n_max=2, n_objects=4).trace()
    other = play(3, 300, n_robots=3, n_max=2, n_objects=4).trace()
    assert first == again
    assert first[1:] != other[1:]


def test_trace_needs_recording():
    env = ost_v0.parallel_env()
    env.reset(seed=0)
    with pytest.raises(ValueError, match="record_trace=True"):
        env.trace()
