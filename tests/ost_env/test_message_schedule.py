"""A message schedule holds messages back in the channel: per pair first in, first out, held
copies in flight, released once the receiver has changed state often enough."""

from __future__ import annotations

from dataclasses import dataclass, field

import pytest

from ost_env.channel import Channel
from ost_env.env import OSTParallelEnv
from ost_env.message_schedule import MessageSchedule
from protocols.messages import TO_OTHERS, Message


@dataclass
class HoldFrom:
    """Holds every copy from ``sender`` until tick ``until``; notes what it was asked."""

    sender: int
    until: int
    asked: list[tuple[int, int, int]] = field(default_factory=list)

    def admit(self, message: Message, receiver: int, tick: int) -> bool:
        self.asked.append((message.id, receiver, tick))
        return message.sender != self.sender or tick >= self.until


def ids(inboxes: list[list[Message]]) -> list[list[int]]:
    return [[m.id for m in box] for box in inboxes]


def test_a_held_copy_stays_in_flight_and_keeps_its_pair_in_order():
    ch = Channel(3, latency=1)
    ch.schedule = HoldFrom(sender=0, until=4)
    ch.send(0, TO_OTHERS, "help", tick=1)  # id 0: to 1 and 2
    ch.send(1, 2, "reply", tick=1)  # id 1
    assert ids(ch.deliver(2)) == [[], [], [1]]  # robot 0's broadcast is held at both receivers
    assert [(m.id, m.receiver) for m in ch.in_flight] == [(0, 1), (0, 2)]
    ch.send(0, 2, "accept", tick=2)  # id 2: behind the held help on pair (0, 2)
    ch.send(1, 2, "reply", tick=2)  # id 3: another pair, not held
    assert ids(ch.deliver(3)) == [[], [], [3]]
    assert [(m.id, m.receiver) for m in ch.in_flight] == [(0, 1), (0, 2), (2, 2)]
    assert ids(ch.deliver(4)) == [[], [0], [0, 2]]  # released in send order
    assert ch.in_flight == () and ch.held == ()


def test_a_copy_behind_a_held_one_is_not_asked():
    ch = Channel(2, latency=1)
    policy = HoldFrom(sender=0, until=3)
    ch.schedule = policy
    ch.send(0, 1, "help", tick=1)
    ch.send(0, 1, "accept", tick=1)
    ch.deliver(2)
    assert policy.asked == [(0, 1, 2)]  # the second waits behind the first without a question
    assert ids(ch.deliver(3)) == [[], [0, 1]]


def test_no_schedule_no_change():
    a, b = Channel(3, latency=2), Channel(3, latency=2)
    b.schedule = HoldFrom(sender=-5, until=0)  # admits everything
    for ch in (a, b):
        ch.send(0, TO_OTHERS, "help", tick=1)
        ch.send(2, 0, "reply", tick=2)
    for tick in range(1, 6):
        assert ids(a.deliver(tick)) == ids(b.deliver(tick))


def test_schedule_from_records_counts_state_changes_before_each_delivery():
    records = [
        {"type": "header"},
        {"type": "rule", "robot": 0, "state": "SEARCHING", "next_state": "WAITING"},
        {"type": "delivery", "sender": 2, "receiver": 0, "id": 1},
        {"type": "rule", "robot": 0, "state": "WAITING", "next_state": "WAITING"},  # no change
        {"type": "rule", "robot": 0, "state": "WAITING", "next_state": "CARRYING"},
        {"type": "delivery", "sender": 1, "receiver": 0, "id": 0},
        {"type": "delivery", "sender": 0, "receiver": 1, "id": 2},
        {"type": "delivery", "sender": 2, "receiver": 0, "id": 3},
    ]
    schedule = MessageSchedule.from_records(records)
    assert schedule.after == {(2, 0): (1, 2), (1, 0): (2,), (0, 1): (0,)}


def test_schedule_checks_its_input_and_its_env():
    with pytest.raises(ValueError, match="ints >= 0"):
        MessageSchedule({(0, 1): [-1]})
    env = OSTParallelEnv(n_robots=2, n_objects=1, n_max=2)
    env.reset(seed=0)
    with pytest.raises(ValueError, match="record_trace=True"):
        MessageSchedule({}).attach(env)
    env = OSTParallelEnv(n_robots=2, n_objects=1, n_max=2, record_trace=True)
    env.reset(seed=0)
    env.step({a: 0 for a in env.agents})
    with pytest.raises(ValueError, match="right after reset"):
        MessageSchedule({}).attach(env)
    with pytest.raises(RuntimeError, match="attach"):
        MessageSchedule({}).admit(Message(0, "help", 0, 1, 0), 1, 1)


def test_an_env_message_waits_for_its_receivers_state_changes():
    """Default seed 0 (3 robots): robot 2's help broadcast (message 0, tick 158) is the
    episode's first message. Holding robot 1's copy until robot 1 has changed state once:
    robot 0's copy arrives one latency after sending, robot 1's not before its first state
    change (counted here from the env's fired rules)."""
    env = OSTParallelEnv(n_robots=3, n_objects=3, record_trace=True)
    env.reset(seed=0)
    MessageSchedule({(2, 1): [1]}).attach(env)
    changes = {r: 0 for r in range(3)}
    seen = 0
    got: dict[int, tuple[int, int]] = {}  # receiver -> (tick, its state changes by then)
    real = env.channel.deliver

    def watch(tick: int) -> list[list[Message]]:
        nonlocal seen
        for f in env.manager.engine.firings[seen:]:
            changes[f.robot] += f.state != f.next_state
        seen = len(env.manager.engine.firings)
        boxes = real(tick)
        for r in (0, 1):
            if any(m.id == 0 for m in boxes[r]):
                got[r] = (tick, changes[r])
        return boxes

    env.channel.deliver = watch  # type: ignore[method-assign]
    while env.agents and 1 not in got:
        env.step({a: 0 for a in env.agents})
    first = env.channel.log[0]
    assert (first.id, first.sender, first.sent_tick) == (0, 2, 158)
    assert got[0] == (158 + env.config.latency, 0)
    tick, before = got[1]
    assert before == 1 and tick > 159  # held until robot 1 changed state, then at once
    assert changes[1] == 1
