"""The deadlock oracle's persistence rule, on hand-made verdict sequences and a real channel."""

from __future__ import annotations

import numpy as np
import pytest

from ost_env.channel import Channel
from ost_env.oracle import DeadlockOracle

NEEDED = np.array([3, 3], dtype=np.int64)
STILL = np.zeros(2, dtype=bool)
STUCK = np.array([0, 0], dtype=np.int64)  # two robots at object 0, which needs three
FREE = np.array([0, -1], dtype=np.int64)  # robot 1 is committed to nothing


def oracle(latency: int = 1) -> tuple[DeadlockOracle, Channel]:
    channel = Channel(2, latency=latency)
    return DeadlockOracle(2, channel), channel


@pytest.mark.parametrize("latency", [1, 3])
def test_a_verdict_counts_once_it_outlasts_the_round_trip(latency):
    o, _ = oracle(latency)
    for _ in range(2 * latency):
        assert not o.update(STUCK, NEEDED, STILL)
    assert o.verdict and o.entered == 0 and o.ticks == 0
    assert o.update(STUCK, NEEDED, STILL)  # held 2 x latency + 1 ticks, nothing in flight
    assert o.entered == 1 and o.ticks == 2 * latency + 1  # counted from its first tick
    assert o.update(STUCK, NEEDED, STILL) and o.ticks == 2 * latency + 2
    assert o.unresolved == 1
    o.update(FREE, NEEDED, STILL)
    assert o.resolved == 1 and o.unresolved == 0 and o.transient == 0


@pytest.mark.parametrize("latency", [1, 3])
def test_a_verdict_within_the_round_trip_is_transient(latency):
    o, _ = oracle(latency)
    for _ in range(2 * latency):
        o.update(STUCK, NEEDED, STILL)
    o.update(FREE, NEEDED, STILL)
    assert o.entered == o.resolved == o.ticks == 0 and o.transient == 1
    o.update_free()  # a second free tick ends nothing
    assert o.transient == 1


def test_no_verdict_is_confirmed_while_a_message_is_in_flight():
    o, channel = oracle(latency=1)
    tick = 0
    # A message is sent on every tick of the first ten: one is always in flight.
    for tick in range(1, 11):
        channel.deliver(tick)
        channel.send(0, 1, "reject", tick)
        assert not o.update(STUCK, NEEDED, STILL)
    assert o.held == 10 and o.entered == 0
    channel.deliver(tick + 1)  # the last one lands; nothing new is sent
    assert not channel.in_flight
    assert o.update(STUCK, NEEDED, STILL)
    assert o.entered == 1 and o.ticks == 11
    # Once confirmed, messages in flight (the protocol's own deadlock handling) change nothing.
    channel.send(0, 1, "isblocked", tick + 1)
    assert o.update(STUCK, NEEDED, STILL) and o.ticks == 12


def test_the_verdict_itself():
    o, _ = oracle()
    moving = np.array([False, True])
    for committed, needed, move in [
        (FREE, NEEDED, STILL),  # a robot committed to nothing
        (STUCK, NEEDED, moving),  # an object moving
        (STUCK, np.array([2, 3], dtype=np.int64), STILL),  # object 0's group is complete
        (np.array([0, 1], dtype=np.int64), np.array([3, 1], dtype=np.int64), STILL),  # 1 is
    ]:
        for _ in range(5):
            assert not o.update(committed, needed, move)
        assert not o.verdict and o.held == 0
    # each robot at its own incomplete object: a verdict
    for _ in range(3):
        o.update(np.array([0, 1], dtype=np.int64), NEEDED, STILL)
    assert o.deadlocked and o.entered == 1 and o.transient == 0


def test_update_free_resolves_a_confirmed_deadlock():
    o, _ = oracle()
    for _ in range(4):
        o.update(STUCK, NEEDED, STILL)
    o.update_free()
    assert (o.entered, o.resolved, o.unresolved, o.ticks) == (1, 1, 0, 4)
    assert not o.verdict and o.held == 0
