"""The rule engine and the protocol manager, driven by hand against a fake world."""

from __future__ import annotations

import itertools
import re
from dataclasses import dataclass, field
from pathlib import Path

import pytest

from protocols.agent import Agent
from protocols.decisions import ChoiceShape, DecisionPoint, FunctionDecider, HelpRequest
from protocols.engine import Firing
from protocols.loader import load
from protocols.manager import ProtocolManager
from protocols.messages import TO_ALL, TO_OTHERS, Job, Message
from protocols.model import Event, State

_ids = itertools.count(1000)


@dataclass
class FakeHost:
    """A world reduced to what ``protocols.host.Host`` asks for, recording what robots do."""

    positions: dict[int, tuple[float, float]] = field(default_factory=dict)
    tick: int = 0
    sent: list[Message] = field(default_factory=list)
    grasps: list[tuple[int, Job]] = field(default_factory=list)
    releases: list[int] = field(default_factory=list)
    unfinished: bool = True
    at_job: bool = True  # every robot with a job stands at its object, its group incomplete

    def position(self, robot: int) -> tuple[float, float]:
        return self.positions[robot]

    def send(
        self, sender: int, receiver: int, kind: str, job: Job | None = None, slot: int = 0
    ) -> None:
        self.sent.append(
            Message(
                id=next(_ids),
                kind=kind,
                sender=sender,
                receiver=receiver,
                sent_tick=self.tick,
                job=job,
                position=self.positions[sender],
                slot=slot,
            )
        )

    def grasp(self, robot: int, job: Job) -> None:
        self.grasps.append((robot, job))

    def release(self, robot: int) -> None:
        self.releases.append(robot)

    def subarea_unfinished(self, robot: int) -> bool:
        return self.unfinished

    def waiting_at_job(self, robot: int) -> bool:
        return self.at_job

    def take(self) -> list[tuple[str, int, int, int | None, int]]:
        """What was sent since the last call: (kind, sender, receiver, object id, slot)."""
        out = [
            (m.kind, m.sender, m.receiver, m.job.object_id if m.job else None, m.slot)
            for m in self.sent
        ]
        self.sent.clear()
        return out


def job(owner: int, location: tuple[float, float], n_required: int = 2) -> Job:
    return Job(
        object_id=100 + owner, location=location, n_required=n_required, owner=owner, found_tick=0
    )


def msg(
    kind: str,
    sender: int,
    receiver: int,
    about: Job | None = None,
    position: tuple[float, float] | None = None,
    slot: int = 0,
) -> Message:
    return Message(next(_ids), kind, sender, receiver, 0, about, position, slot)


POSITIONS = {0: (0.0, 0.0), 1: (10.0, 0.0), 2: (20.0, 0.0), 3: (5.0, 5.0)}
LARGE = Event.parse("D-large-object")
WAIT_TIMEOUT = Event.parse("C-wait-timeout")


@pytest.fixture
def host() -> FakeHost:
    return FakeHost(positions=dict(POSITIONS))


def make(host: FakeHost, script: str = "hcp", n: int = 4, **kwargs: object) -> ProtocolManager:
    return ProtocolManager(load(script), n, host, record=True, **kwargs)  # type: ignore[arg-type]


def state(manager: ProtocolManager, robot: int) -> str:
    return manager.agents[robot].state.name


def deliver(manager: ProtocolManager, robot: int, *messages: Message) -> None:
    manager.engine.deliver(manager.agents[robot], list(messages))


def rules(manager: ProtocolManager) -> list[tuple[int, str]]:
    """(robot, rule) of every firing since the last call."""
    out = [(f.robot, f.rule) for f in manager.engine.firings]
    manager.engine.firings.clear()
    return out


def to_waiting(manager: ProtocolManager, robot: int, j: Job) -> None:
    assert manager.engine.raise_event(manager.agents[robot], LARGE, job=j)
    manager.host.take()  # type: ignore[attr-defined]


def to_blocked(manager: ProtocolManager, robot: int, j: Job) -> None:
    to_waiting(manager, robot, j)
    assert manager.engine.raise_event(manager.agents[robot], WAIT_TIMEOUT)
    assert state(manager, robot) == "BLOCKED"
    manager.host.take()  # type: ignore[attr-defined]


# -- help, offer, select -------------------------------------------------------------------
def test_h1_sends_help_to_others_and_waits(host: FakeHost):
    manager = make(host)
    j0 = job(0, (1.0, 1.0))
    assert state(manager, 0) == "SEARCHING"
    assert manager.engine.raise_event(manager.agents[0], LARGE, job=j0) is True
    assert state(manager, 0) == "WAITING"
    assert host.take() == [("help", 0, TO_OTHERS, 100, 0)]
    assert manager.agents[0].memory.job == j0
    assert manager.agents[0].last_rule is not None and manager.agents[0].last_rule.label == "H1"
    assert manager.engine.firings == [
        Firing(0, 0, "search", "SEARCHING", "D-large-object", "S-help", "WAITING", "H1")
    ]
    # an event with no rule in the current state fires nothing and changes nothing
    assert manager.engine.raise_event(manager.agents[0], Event.parse("C-at-home")) is False
    assert state(manager, 0) == "WAITING"


def test_offer_goes_to_the_nearest_requester_and_the_other_waits(host: FakeHost):
    manager = make(host)
    far, near = job(0, (0.0, 0.0)), job(2, (12.0, 0.0))
    help_far, help_near = msg("help", 0, TO_OTHERS, far), msg("help", 2, TO_OTHERS, near)
    deliver(manager, 1, help_far, help_near)
    assert host.take() == [("reply", 1, 2, 102, 0)]
    assert state(manager, 1) == "S-REPLY"
    assert manager.agents[1].deferred == [help_far]
    assert manager.agents[1].memory.offered == near
    assert rules(manager) == [(1, "H2")]
    # the reject returns it to SEARCHING, where the deferred request is offered at once
    deliver(manager, 1, msg("reject", 2, 1, near))
    assert rules(manager) == [(1, "H9"), (1, "H2")]
    assert host.take() == [("reply", 1, 0, 100, 0)]
    assert state(manager, 1) == "S-REPLY"
    assert manager.agents[1].deferred == []
    assert manager.agents[1].memory.offered == far


def test_offer_to_the_first_request_enqueues_the_second(host: FakeHost):
    manager = make(host)
    near, far = job(2, (11.0, 0.0)), job(0, (0.0, 0.0))
    help_near, help_far = msg("help", 2, TO_OTHERS, near), msg("help", 0, TO_OTHERS, far)
    deliver(manager, 1, help_near, help_far)
    assert host.take() == [("reply", 1, 2, 102, 0)]
    assert rules(manager) == [(1, "H2"), (1, "H7")]
    assert manager.agents[1].deferred == [help_far]


@pytest.mark.parametrize(
    ("start", "reply_state", "back"),
    [
        ("RETURNING", "R-REPLY", "RETURNING"),
        ("I-RETURNING", "I-REPLY", "IDLE"),
        ("SUB-FIN", "I-REPLY", "IDLE"),
        ("IDLE", "I-REPLY", "IDLE"),
    ],
)
def test_each_avail_state_offers_and_returns(
    host: FakeHost, start: str, reply_state: str, back: str
):
    manager = make(host)
    agent = manager.agents[1]
    agent.enter(State(start), 0)
    j0 = job(0, (0.0, 0.0))
    deliver(manager, 1, msg("help", 0, TO_OTHERS, j0))
    assert (state(manager, 1), host.take()) == (reply_state, [("reply", 1, 0, 100, 0)])
    deliver(manager, 1, msg("reject", 0, 1, j0))
    assert state(manager, 1) == back
    assert agent.memory.offered is None


def test_accept_sends_a_replying_robot_helping_with_the_job_and_slot(host: FakeHost):
    manager = make(host)
    j0 = job(0, (0.0, 0.0))
    deliver(manager, 1, msg("help", 0, TO_OTHERS, j0))
    deliver(manager, 1, msg("accept", 0, 1, j0, slot=1))
    assert state(manager, 1) == "HELPING"
    memory = manager.agents[1].memory
    assert (memory.job, memory.slot, memory.offered) == (j0, 1, None)
    assert manager.engine.raise_event(manager.agents[1], Event.parse("C-group-complete"))
    assert state(manager, 1) == "CARRYING"
    assert host.grasps == [(1, j0)]


def test_select_partner_accepts_the_nearest_and_rejects_the_rest(host: FakeHost):
    manager = make(host)
    j0 = job(0, (0.0, 0.0), n_required=3)
    to_waiting(manager, 0, j0)
    replies = [
        msg("reply", 1, 0, j0, position=(9.0, 0.0)),
        msg("reply", 2, 0, j0, position=(1.0, 0.0)),
        msg("reply", 3, 0, j0, position=(3.0, 0.0)),
    ]
    deliver(manager, 0, *replies)
    assert host.take() == [
        ("reject", 0, 1, 100, 0),
        ("accept", 0, 2, 100, 1),
        ("accept", 0, 3, 100, 2),
    ]
    assert manager.agents[0].memory.partners == [2, 3]
    assert state(manager, 0) == "WAITING"
    assert rules(manager) == [(0, "H1"), (0, "H12")]  # one decision for the whole batch
    # a further reply once the group is full is rejected
    deliver(manager, 0, msg("reply", 1, 0, j0, position=(0.5, 0.0)))
    assert host.take() == [("reject", 0, 1, 100, 0)]
    assert manager.agents[0].memory.partners == [2, 3]


def test_a_message_a_decision_takes_from_the_batch_is_learned_as_delivered(host: FakeHost):
    # robot 3 had said it is blocked; its reply arrives in the same tick as robot 1's and is
    # taken by robot 1's M-select-partner: it is delivered all the same, so robot 0 forgets
    # that robot 3 is blocked (as it does when the reply is the trigger)
    manager = make(host)
    j0 = job(0, (0.0, 0.0), n_required=3)
    to_waiting(manager, 0, j0)
    manager.agents[0].memory.blocked_peers[3] = job(3, (5.0, 5.0))
    deliver(manager, 0, msg("reply", 1, 0, j0, (9.0, 0.0)), msg("reply", 3, 0, j0, (3.0, 0.0)))
    assert sorted(manager.agents[0].memory.partners) == [1, 3]
    assert manager.agents[0].memory.blocked_peers == {}


def test_select_partner_accepts_all_when_fewer_replies_than_needed(host: FakeHost):
    manager = make(host)
    j0 = job(0, (0.0, 0.0), n_required=3)
    to_waiting(manager, 0, j0)
    deliver(manager, 0, msg("reply", 2, 0, j0, position=(1.0, 0.0)))
    deliver(manager, 0, msg("reply", 1, 0, j0, position=(9.0, 0.0)))
    assert host.take() == [("accept", 0, 2, 100, 1), ("accept", 0, 1, 100, 2)]


def test_select_partner_rejects_a_reply_about_another_job(host: FakeHost):
    manager = make(host)
    to_waiting(manager, 0, job(0, (0.0, 0.0)))
    other = job(3, (5.0, 5.0))
    deliver(manager, 0, msg("reply", 1, 0, other, position=(1.0, 0.0)))
    assert host.take() == [("reject", 0, 1, 103, 0)]
    assert manager.agents[0].memory.partners == []


def test_late_reply_is_rejected_outside_waiting_and_blocked(host: FakeHost):
    manager = make(host)
    j2 = job(2, (20.0, 0.0))
    deliver(manager, 1, msg("reply", 3, 1, j2, position=(5.0, 5.0)))
    assert host.take() == [("reject", 1, 3, 102, 0)]
    assert state(manager, 1) == "SEARCHING"
    assert rules(manager) == [(1, "X10")]


def test_reply_kept_in_blocked_is_handled_on_entering_waiting(host: FakeHost):
    manager = make(host)
    j0 = job(0, (0.0, 0.0))
    to_waiting(manager, 0, j0)
    assert manager.engine.raise_event(manager.agents[0], WAIT_TIMEOUT)
    assert host.take() == [("isblocked", 0, TO_OTHERS, 100, 0)]
    reply = msg("reply", 1, 0, j0, position=(10.0, 0.0))
    deliver(manager, 0, reply)
    assert host.take() == []
    assert manager.agents[0].deferred == [reply]
    deliver(manager, 0, msg("notblocked", 2, 0))
    assert state(manager, 0) == "WAITING"
    assert host.take() == [("accept", 0, 1, 100, 1)]
    assert manager.agents[0].deferred == []
    assert rules(manager) == [(0, "H1"), (0, "H13"), (0, "H15"), (0, "H12")]


def test_a_reply_re_enters_waiting_and_restarts_its_wait_while_a_stay_does_not(host: FakeHost):
    # hcp's H12 names WAITING as its next state: the requester re-enters it, so its time in
    # state (the wait timeout's clock) counts from the reply; hcp-literal's H12 (-) stays
    j0 = job(0, (0.0, 0.0))
    for script, entered in (("hcp", 7), ("hcp-literal", 0)):
        manager = make(host, script)
        to_waiting(manager, 0, j0)
        manager.engine.firings.clear()
        host.tick = 7
        deliver(manager, 0, msg("reply", 1, 0, j0, position=(10.0, 0.0)))
        assert host.take() == [("accept", 0, 1, 100, 1)]
        assert state(manager, 0) == "WAITING"
        assert manager.agents[0].entered_tick == entered
        (firing,) = manager.engine.firings
        assert (firing.rule, firing.next_state, firing.reentered) == (
            "H12",
            "WAITING",
            script == "hcp",
        )
        host.tick = 0


def test_a_blocked_requester_whose_partners_arrived_carries(host: FakeHost):
    # X17: without it the helpers would carry (X5) while the requester stays BLOCKED
    manager = make(host)
    j0 = job(0, (0.0, 0.0))
    to_waiting(manager, 0, j0)
    assert manager.engine.raise_event(manager.agents[0], WAIT_TIMEOUT)
    host.take()
    assert state(manager, 0) == "BLOCKED"
    assert manager.engine.raise_event(manager.agents[0], Event.parse("C-partners-arrived"))
    assert state(manager, 0) == "CARRYING"
    assert host.grasps == [(0, j0)]
    assert rules(manager)[-1] == (0, "X17")
    literal = make(host, "hcp-literal")
    to_waiting(literal, 0, j0)
    assert literal.engine.raise_event(literal.agents[0], WAIT_TIMEOUT)
    assert not literal.engine.raise_event(literal.agents[0], Event.parse("C-partners-arrived"))
    assert state(literal, 0) == "BLOCKED"


def test_reply_dropped_where_no_keep_applies(host: FakeHost):
    manager = make(host, "hcp-no-deadlock-handling")
    # the same message in a state of another script without a keep line is not held
    manager.agents[1].enter(State("HELPING"), 0)
    deliver(manager, 1, msg("accept", 0, 1, job(0, (0.0, 0.0))))
    assert manager.agents[1].deferred == []
    assert state(manager, 1) == "HELPING"


# -- deadlock handling ---------------------------------------------------------------------
@pytest.mark.parametrize(
    ("script", "answers"), [("hcp", []), ("hcp-literal", [("notblocked", 1, 0, 100, 0)])]
)
def test_h14_blocked_robot_answers_isblocked_only_in_the_literal_script(
    host: FakeHost, script: str, answers: list[tuple[str, int, int, int | None, int]]
):
    manager = make(host, script)
    to_blocked(manager, 1, job(1, (10.0, 0.0)))
    deliver(manager, 1, msg("isblocked", 0, TO_OTHERS, job(0, (0.0, 0.0))))
    assert host.take() == answers
    assert state(manager, 1) == "BLOCKED"
    # a robot that is neither WAITING nor BLOCKED answers in both scripts
    deliver(manager, 2, msg("isblocked", 0, TO_OTHERS, job(0, (0.0, 0.0))))
    assert host.take() == [("notblocked", 2, 0, 100, 0)]
    # a WAITING robot does not answer in either
    to_waiting(manager, 3, job(3, (5.0, 5.0)))
    deliver(manager, 3, msg("isblocked", 0, TO_OTHERS, job(0, (0.0, 0.0))))
    assert host.take() == []


def test_literal_h14_makes_two_blocked_robots_unblock_each_other(host: FakeHost):
    """Defect 1 of protocol.md: under hcp-literal two robots that time out together answer
    each other notblocked and both return to WAITING; under hcp both stay BLOCKED."""
    for script, expected in (("hcp-literal", "WAITING"), ("hcp", "BLOCKED")):
        h = FakeHost(positions=dict(POSITIONS))
        manager = make(h, script)
        j0, j1 = job(0, (0.0, 0.0)), job(1, (10.0, 0.0))
        to_blocked(manager, 0, j0)
        to_blocked(manager, 1, j1)
        deliver(manager, 0, msg("isblocked", 1, TO_OTHERS, j1))
        deliver(manager, 1, msg("isblocked", 0, TO_OTHERS, j0))
        for m in h.take():
            deliver(manager, m[2], msg(m[0], m[1], m[2]))
        assert (state(manager, 0), state(manager, 1)) == (expected, expected), script


def test_blocked_timeout_broadcasts_blocked_to_all(host: FakeHost):
    manager = make(host)
    to_blocked(manager, 0, job(0, (0.0, 0.0)))
    assert manager.engine.raise_event(manager.agents[0], Event.parse("C-blocked-timeout"))
    assert host.take() == [("blocked", 0, TO_ALL, 100, 0)]
    assert state(manager, 0) == "BLOCKED"


def test_resolution_lower_priority_replies_to_highest_which_waits(host: FakeHost):
    manager = make(host)
    j0, j1 = job(0, (0.0, 0.0)), job(1, (10.0, 0.0))
    to_blocked(manager, 0, j0)
    to_blocked(manager, 1, j1)
    # robot 1 (lower priority by index) hears robot 0's blocked: it offers help to robot 0
    deliver(manager, 1, msg("blocked", 0, TO_ALL, j0))
    assert host.take() == [("reply", 1, 0, 100, 0)]
    assert state(manager, 1) == "BLOCKED"
    assert manager.agents[1].memory.offered == j0
    # ... once per stay in BLOCKED
    deliver(manager, 1, msg("blocked", 0, TO_ALL, j0))
    assert host.take() == []
    # robot 0 (the highest) hears robot 1's blocked: it goes back to WAITING
    deliver(manager, 0, msg("blocked", 1, TO_ALL, j1))
    assert host.take() == []
    assert state(manager, 0) == "WAITING"
    assert rules(manager)[-1] == (0, "H17")
    # robot 1's reply reaches robot 0 in WAITING; the accept sends robot 1 HELPING with job 0
    deliver(manager, 0, msg("reply", 1, 0, j0, position=(10.0, 0.0)))
    (accept,) = host.sent
    assert host.take() == [("accept", 0, 1, 100, 1)]
    deliver(manager, 1, accept)
    assert state(manager, 1) == "HELPING"
    assert manager.agents[1].memory.job == j0
    assert rules(manager) == [(0, "H12"), (1, "H18")]


def test_a_blocked_robot_with_an_offer_out_holds_it_until_answered(host: FakeHost):
    """H15-H17, X16, X17 guarded by no-offer-out; X20, X21: robot 2, BLOCKED, offers help to
    robot 1; until that offer is answered it offers nobody else (a second offer could be
    accepted by a second owner), broadcasts no blocked, answers isblocked, and stays BLOCKED
    on a notblocked, a partner's withdraw (asking for help again) and its partners' arrival;
    the reject ends the offer."""
    manager = make(host)
    j0, j1, j2 = job(0, (0.0, 0.0)), job(1, (10.0, 0.0)), job(2, (20.0, 0.0), n_required=3)
    to_waiting(manager, 2, j2)
    deliver(manager, 2, msg("reply", 3, 2, j2, position=(5.0, 5.0)))  # robot 3 joins its group
    assert host.take() == [("accept", 2, 3, 102, 1)]
    assert manager.engine.raise_event(manager.agents[2], WAIT_TIMEOUT)
    host.take()
    deliver(manager, 2, msg("blocked", 1, TO_ALL, j1))  # robot 2 knows of 1 and 2: offers to 1
    assert host.take() == [("reply", 2, 1, 101, 0)]
    deliver(manager, 2, msg("isblocked", 0, TO_OTHERS, j0))  # X20: it will help or wait again
    assert host.take() == [("notblocked", 2, 0, 100, 0)]
    deliver(manager, 2, msg("blocked", 0, TO_ALL, j0))  # robot 0 now ranks first: no offer
    assert host.take() == []
    assert not manager.engine.raise_event(manager.agents[2], Event.parse("C-blocked-timeout"))
    deliver(manager, 2, msg("notblocked", 0, 2, j2))  # H15 held
    assert not manager.engine.raise_event(manager.agents[2], Event.parse("C-partners-arrived"))
    assert host.take() == [] and state(manager, 2) == "BLOCKED"
    deliver(manager, 2, msg("withdraw", 3, 2, j2))  # X21: asks for help again, still BLOCKED
    assert host.take() == [("help", 2, TO_OTHERS, 102, 0)] and state(manager, 2) == "BLOCKED"
    assert manager.agents[2].memory.partners == []
    assert [r for _, r in rules(manager)][-3:] == ["H17", "X20", "X21"]
    deliver(manager, 2, msg("reject", 1, 2, j1))  # H19: back to WAITING, no offer out
    assert state(manager, 2) == "WAITING" and manager.agents[2].memory.offered is None
    # BLOCKED again with no offer out: it is silent to isblocked, resolves and broadcasts
    assert manager.engine.raise_event(manager.agents[2], WAIT_TIMEOUT)
    host.take()
    deliver(manager, 2, msg("isblocked", 0, TO_OTHERS, j0))
    assert host.take() == []
    assert manager.engine.raise_event(manager.agents[2], Event.parse("C-blocked-timeout"))
    assert host.take() == [("blocked", 2, TO_ALL, 102, 0)]
    deliver(manager, 2, msg("notblocked", 0, 2, j2))  # H15
    assert state(manager, 2) == "WAITING"


def test_resolution_leaving_own_job_rejects_accepted_partners(host: FakeHost):
    manager = make(host)
    j1 = job(1, (10.0, 0.0), n_required=3)
    to_waiting(manager, 1, j1)
    deliver(manager, 1, msg("reply", 3, 1, j1, position=(5.0, 5.0)))
    assert host.take() == [("accept", 1, 3, 101, 1)]
    assert manager.engine.raise_event(manager.agents[1], WAIT_TIMEOUT)
    host.take()
    j0 = job(0, (0.0, 0.0))
    deliver(manager, 1, msg("accept", 0, 1, j0, slot=1))
    assert state(manager, 1) == "HELPING"
    assert host.take() == [("reject", 1, 3, 101, 0)]
    assert manager.agents[1].memory.partners == []
    # the rejected partner, HELPING robot 1's old job, goes back to its own work (X11/X12)
    helper = manager.agents[3]
    helper.enter(State("HELPING"), 0)
    helper.memory.job = j1
    host.unfinished = False
    deliver(manager, 3, msg("reject", 1, 3, j1))
    assert state(manager, 3) == "I-RETURNING"
    assert helper.memory.job is None


@pytest.mark.parametrize(
    ("unfinished", "after", "label"), [(True, "RETURNING", "X22"), (False, "I-RETURNING", "X23")]
)
def test_a_carrying_helper_rejected_by_its_requester_lets_go(
    host: FakeHost, unfinished: bool, after: str, label: str
):
    # X22, X23: robot 3 has grasped robot 1's object (X5) when robot 1 leaves the job (H18)
    manager = make(host)
    j1 = job(1, (10.0, 0.0))
    helper = manager.agents[3]
    helper.enter(State("HELPING"), 0)
    helper.memory.job = j1
    assert manager.engine.raise_event(helper, Event.parse("C-group-complete"))
    assert state(manager, 3) == "CARRYING"
    assert host.grasps == [(3, j1)]
    rules(manager)
    host.unfinished = unfinished
    deliver(manager, 3, msg("reject", 1, 3, j1))
    assert rules(manager) == [(3, label)]
    assert state(manager, 3) == after
    assert host.releases == [3]
    assert helper.memory.job is None


def test_resolution_with_priority_by_object_size(host: FakeHost):
    manager = make(host, priority="object-size")
    j0, j1 = job(0, (0.0, 0.0), n_required=2), job(1, (10.0, 0.0), n_required=3)
    to_blocked(manager, 0, j0)
    to_blocked(manager, 1, j1)
    deliver(manager, 0, msg("blocked", 1, TO_ALL, j1))
    assert host.take() == [("reply", 0, 1, 101, 0)]
    deliver(manager, 1, msg("blocked", 0, TO_ALL, j0))
    assert state(manager, 1) == "WAITING"


# -- order, guards -------------------------------------------------------------------------
def test_firing_order_follows_send_order(host: FakeHost):
    manager = make(host)
    deliver(
        manager,
        1,
        msg("isblocked", 2, TO_OTHERS, job(2, (20.0, 0.0))),
        msg("reply", 3, 1, job(3, (5.0, 5.0))),
        msg("isblocked", 0, TO_OTHERS, job(0, (0.0, 0.0))),
    )
    assert rules(manager) == [(1, "H14"), (1, "X10"), (1, "H14")]
    assert host.take() == [
        ("notblocked", 1, 2, 102, 0),
        ("reject", 1, 3, 103, 0),
        ("notblocked", 1, 0, 100, 0),
    ]


def test_each_message_sees_the_state_the_previous_one_left(host: FakeHost):
    manager = make(host)
    j0, j2 = job(0, (0.0, 0.0)), job(2, (20.0, 0.0))
    deliver(manager, 1, msg("help", 0, TO_OTHERS, j0))
    host.take()
    rules(manager)
    deliver(manager, 1, msg("reject", 0, 1, j0), msg("help", 2, TO_OTHERS, j2))
    assert [(f.state, f.rule, f.next_state) for f in manager.engine.firings] == [
        ("S-REPLY", "H9", "SEARCHING"),
        ("SEARCHING", "H2", "S-REPLY"),
    ]
    assert host.take() == [("reply", 1, 2, 102, 0)]


@pytest.mark.parametrize(
    ("unfinished", "after", "label"), [(True, "RETURNING", "X6"), (False, "I-RETURNING", "X7")]
)
def test_guarded_alternatives_pick_by_the_guard(
    host: FakeHost, unfinished: bool, after: str, label: str
):
    manager = make(host)
    small = job(0, (1.0, 1.0), n_required=1)
    assert manager.engine.raise_event(manager.agents[0], Event.parse("D-small-object"), job=small)
    assert state(manager, 0) == "CARRYING"
    assert host.grasps == [(0, small)]
    host.unfinished = unfinished
    assert manager.engine.raise_event(manager.agents[0], Event.parse("C-delivered"))
    assert state(manager, 0) == after
    assert rules(manager) == [(0, "X1"), (0, label)]
    assert host.releases == [0]
    assert manager.agents[0].memory.job is None


# -- the manager ---------------------------------------------------------------------------
def test_switching_protocol_changes_which_rule_fires(host: FakeHost):
    manager = make(host)
    manager.add(load("hcp-literal").default)
    for robot in (1, 2):
        to_blocked(manager, robot, job(robot, POSITIONS[robot]))
    manager.activate("hcp-literal", [1])
    assert manager.agents[1].protocol.name == "hcp-literal"
    assert manager.agents[2].protocol.name == "hcp"
    assert state(manager, 1) == "BLOCKED"  # the state survives the switch
    for robot in (1, 2):
        deliver(manager, robot, msg("isblocked", 0, TO_OTHERS, job(0, (0.0, 0.0))))
    assert host.take() == [("notblocked", 1, 0, 100, 0)]
    manager.activate("hcp")
    deliver(manager, 1, msg("isblocked", 0, TO_OTHERS, job(0, (0.0, 0.0))))
    assert host.take() == []
    with pytest.raises(ValueError, match="already loaded"):
        manager.add(load("hcp-literal").default)


def test_switching_to_a_set_without_the_state_enters_its_initial(host: FakeHost):
    manager = make(host)
    manager.add(load("hcp-no-deadlock-handling").default)
    to_blocked(manager, 0, job(0, (0.0, 0.0)))
    manager.activate("hcp-no-deadlock-handling", [0])
    assert state(manager, 0) == "SEARCHING"


def test_delete_refuses_an_active_protocol_set(host: FakeHost):
    manager = make(host)
    with pytest.raises(ValueError, match=r"protocol set 'hcp' is active on robots \[0, 1, 2, 3\]"):
        manager.delete("hcp")
    manager.add(load("hcp-literal").default)
    manager.activate("hcp-literal", [0])
    with pytest.raises(ValueError, match=r"active on robots \[0\]"):
        manager.delete("hcp-literal")
    manager.activate("hcp", [0])
    manager.delete("hcp-literal")
    assert set(manager.library) == {"hcp"}
    with pytest.raises(ValueError, match="unknown protocol set 'hcp-literal'; loaded: hcp"):
        manager.activate("hcp-literal")


def test_learned_decider_pauses_the_robot_where_the_decision_is_raised(host: FakeHost):
    manager = make(host)
    manager.bind(1, "cooperation", "learned")
    assert manager.binding(1, "cooperation") == "learned"
    assert manager.binding(1, "search") == "scripted"
    request = msg("help", 0, TO_OTHERS, job(0, (3.0, 4.0)), position=(0.5, 0.0))
    query = msg("isblocked", 2, TO_OTHERS, job(2, (20.0, 0.0)))
    steps = manager.engine.deliver_steps(manager.agents[1], [request, query])
    point = next(steps)
    assert (point.robot, point.module, point.kind, point.tick) == (
        1,
        "cooperation",
        "offer-help",
        0,
    )
    assert point.options == (HelpRequest(0, 100, (3.0, 4.0), 2, (0.5, 0.0), 0),)
    assert point.scripted == 0 and point.shape is ChoiceShape.INDEX_OR_NONE
    assert manager.agents[1].pending is point
    # paused: nothing of the decision and nothing after it has happened yet
    assert state(manager, 1) == "SEARCHING" and host.take() == []
    assert manager.engine.firings == []
    with pytest.raises(ValueError, match="pending decision"):
        manager.activate("hcp", [1])
    for bad in (1, -1, "0", True, 0.0):
        with pytest.raises(ValueError, match=r"choice must be an option index in 0\.\.0"):
            point.check(bad)
    with pytest.raises(StopIteration):
        steps.send(0)
    assert manager.agents[1].pending is None
    assert state(manager, 1) == "S-REPLY"
    # the rest of the delivery ran after the answer, in order
    assert host.take() == [("reply", 1, 0, 100, 0), ("notblocked", 1, 2, 102, 0)]
    assert rules(manager) == [(1, "H2"), (1, "H14")]
    manager.bind(1, "cooperation", "scripted")
    assert manager.binding(1, "cooperation") == "scripted"


def test_learned_decline_keeps_the_request_and_handles_the_rest(host: FakeHost):
    manager = make(host)
    manager.bind(1, "cooperation", "learned")
    request = msg("help", 0, TO_OTHERS, job(0, (0.0, 0.0)))
    steps = manager.engine.deliver_steps(
        manager.agents[1],
        [
            request,
            msg("isblocked", 2, TO_OTHERS, job(2, (20.0, 0.0))),
            msg("accept", 3, 1, job(3, (5.0, 5.0)), slot=1),  # no rule in SEARCHING: dropped
        ],
    )
    next(steps)
    with pytest.raises(StopIteration):
        steps.send(None)  # decline: no reply, stay SEARCHING
    assert state(manager, 1) == "SEARCHING"
    assert host.take() == [("notblocked", 1, 2, 102, 0)]
    assert manager.agents[1].deferred == [request]


def test_learned_select_partner_options_are_ranked_and_choices_checked(host: FakeHost):
    manager = make(host)
    j0 = job(0, (0.0, 0.0), n_required=2)
    to_waiting(manager, 0, j0)
    manager.bind(0, "cooperation", "learned")
    steps = manager.engine.deliver_steps(
        manager.agents[0],
        [
            msg("reply", 1, 0, j0, position=(9.0, 0.0)),
            msg("reply", 2, 0, j0, position=(1.0, 0.0)),
        ],
    )
    point = next(steps)
    assert point.kind == "select-partner" and point.needed == 1
    assert [o.helper for o in point.options] == [2, 1]  # type: ignore[union-attr]
    assert point.scripted == (0,)
    with pytest.raises(ValueError, match="2 accepted but only 1 helpers are needed"):
        point.check((0, 1))
    with pytest.raises(ValueError, match="tuple of distinct option indices"):
        point.check((0, 0))
    assert host.take() == []
    with pytest.raises(StopIteration):
        steps.send((1,))  # the farther one, by choice
    assert host.take() == [("accept", 0, 1, 100, 1), ("reject", 0, 2, 100, 0)]


def test_scripted_choices_sent_back_reproduce_the_scripted_run():
    def play(learned: bool) -> list[tuple[str, int, int, int | None, int]]:
        host = FakeHost(positions={r: (float(3 * r), 0.0) for r in range(4)})
        manager = make(host)
        if learned:
            for r in range(4):
                manager.bind(r, "cooperation", "learned")
        j0 = job(0, (0.0, 0.0), n_required=3)
        to_waiting(manager, 0, j0)
        batches = [
            (1, [msg("help", 0, TO_OTHERS, j0)]),
            (2, [msg("help", 0, TO_OTHERS, j0), msg("help", 3, TO_OTHERS, job(3, (9.0, 0.0)))]),
            (0, [msg("reply", 1, 0, j0, position=(3.0, 0.0))]),
            (0, [msg("reply", 2, 0, j0, position=(6.0, 0.0))]),
        ]
        for robot, messages in batches:
            steps = manager.engine.deliver_steps(manager.agents[robot], messages)
            try:
                point = next(steps)
                while True:
                    point = steps.send(point.scripted)
            except StopIteration:
                pass
        return host.take()

    scripted = play(False)
    assert len(scripted) >= 4
    assert play(True) == scripted


def test_in_process_decider_answers_without_pausing(host: FakeHost):
    manager = make(host)
    seen: list[DecisionPoint] = []

    def decline(point: DecisionPoint) -> object:
        seen.append(point)
        return None

    manager.bind(1, "cooperation", FunctionDecider(decline))
    deliver(manager, 1, msg("help", 0, TO_OTHERS, job(0, (0.0, 0.0))))
    assert [p.kind for p in seen] == ["offer-help"]
    assert state(manager, 1) == "SEARCHING" and host.take() == []
    manager.bind(1, "cooperation", FunctionDecider(lambda p: 5))
    # the declined request is still deferred: two options now
    with pytest.raises(ValueError, match=r"choice must be an option index in 0\.\.1 or None"):
        deliver(manager, 1, msg("help", 2, TO_OTHERS, job(2, (1.0, 0.0))))


def test_plain_deliver_refuses_a_learned_binding(host: FakeHost):
    manager = make(host)
    manager.bind(1, "cooperation", "learned")
    with pytest.raises(RuntimeError, match="bound to a learned decider"):
        deliver(manager, 1, msg("help", 0, TO_OTHERS, job(0, (0.0, 0.0))))
    assert manager.agents[1].pending is None


# -- bad input to the manager --------------------------------------------------------------
@pytest.mark.parametrize("n", [0, -1, 1.5, "2"])
def test_manager_rejects_bad_robot_counts(host: FakeHost, n: object):
    with pytest.raises(ValueError, match="n_robots must be a positive int"):
        ProtocolManager(load("hcp"), n, host)  # type: ignore[arg-type]


def test_manager_rejects_unknown_priority(host: FakeHost):
    with pytest.raises(
        ValueError, match="unknown priority rule 'size'; valid: index, object-size, discovery-time"
    ):
        make(host, priority="size")


def test_bind_rejects_unknown_module_and_decider(host: FakeHost):
    manager = make(host)
    with pytest.raises(
        ValueError, match=r"unknown module 'vision'.*'search', 'motion', 'cooperation'"
    ):
        manager.bind(0, "vision", "learned")
    with pytest.raises(
        ValueError,
        match=r"decider must be one of \('scripted', 'learned'\) or a Decider, got 'human'",
    ):
        manager.bind(0, "search", "human")


@pytest.mark.parametrize("robots", [[4], [-1], [0, 9]])
def test_robot_indices_out_of_range(host: FakeHost, robots: list[int]):
    manager = make(host)
    bad = [r for r in robots if not 0 <= r < 4]
    with pytest.raises(ValueError, match=re.escape(f"unknown robots {bad}; valid: 0..3")):
        manager.activate("hcp", robots)
    with pytest.raises(ValueError, match=r"valid: 0\.\.3"):
        manager.bind(robots[-1], "search", "learned")


def test_script_assigning_robots_beyond_the_count(host: FakeHost, tmp_path: Path):
    path = tmp_path / "two.ost"
    path.write_text(
        'include "hcp"\nprotocol other = ost-search, ost-motion, hcp-cooperation\n'
        "robots 1, 5 use other\n",
        encoding="utf-8",
    )
    script = load(path)
    with pytest.raises(ValueError, match=r"robots \[5\], but there are only 3 robots \(0\.\.2\)"):
        ProtocolManager(script, 3, host)
    manager = ProtocolManager(script, 6, host)
    assert [a.protocol.name for a in manager.agents] == [
        "hcp",
        "other",
        "hcp",
        "hcp",
        "hcp",
        "other",
    ]


def test_agent_starts_in_the_initial_state(host: FakeHost):
    ps = load("hcp").default
    agent = Agent(0, ps, tick=7)
    assert (agent.state, agent.entered_tick, agent.pending) == (ps.initial, 7, None)
    assert agent.handles(LARGE) and not agent.handles(WAIT_TIMEOUT)


def test_resolution_helps_the_highest_blocked_robot_it_has_heard_of(host: FakeHost):
    manager = make(host)
    j0, j1, j2 = job(0, (0.0, 0.0)), job(1, (10.0, 0.0)), job(2, (20.0, 0.0))
    to_blocked(manager, 2, j2)
    # robot 2 heard robot 0's isblocked earlier; robot 1's blocked then reaches it
    deliver(manager, 2, msg("isblocked", 0, TO_OTHERS, j0))
    assert manager.agents[2].memory.blocked_peers == {0: j0}
    deliver(manager, 2, msg("blocked", 1, TO_ALL, j1))
    assert host.take() == [("reply", 2, 0, 100, 0)]
    # robot 0 rejects the offer (H19: WAITING); robot 2 times out again (BLOCKED); any other
    # message from robot 0 means it is no longer blocked: it is forgotten
    deliver(manager, 2, msg("reject", 0, 2, j0))
    assert manager.engine.raise_event(manager.agents[2], WAIT_TIMEOUT)
    assert state(manager, 2) == "BLOCKED"
    deliver(manager, 2, msg("help", 0, TO_OTHERS, j0))
    assert 0 not in manager.agents[2].memory.blocked_peers
    host.take()
    deliver(manager, 2, msg("blocked", 1, TO_ALL, j1))
    assert host.take() == [("reply", 2, 1, 101, 0)]


def test_duplicate_reply_from_an_accepted_partner_is_ignored(host: FakeHost):
    manager = make(host)
    j0 = job(0, (0.0, 0.0), n_required=3)
    to_waiting(manager, 0, j0)
    deliver(manager, 0, msg("reply", 2, 0, j0, position=(1.0, 0.0)))
    assert host.take() == [("accept", 0, 2, 100, 1)]
    deliver(manager, 0, msg("reply", 2, 0, j0, position=(1.0, 0.0)))
    assert host.take() == []  # no second accept, and no reject that would send it away
    assert manager.agents[0].memory.partners == [2]


KEEP_SCRIPT = """\
states A, B, C
initial A
send S-ping to others
keep R-later in A
moduleset m for core raises D-go, R-later {
  (A, D-go, -, B)
  (B, D-go, -, C)
  (C, R-later, S-ping, A)
}
protocol p = m
"""


def test_kept_message_waits_through_states_without_a_rule(host: FakeHost, tmp_path: Path):
    path = tmp_path / "keep.ost"
    path.write_text(KEEP_SCRIPT, encoding="utf-8")
    manager = ProtocolManager(load(path), 1, host, record=True)
    agent, go = manager.agents[0], Event.parse("D-go")
    later = msg("later", 0, 0)
    deliver(manager, 0, later)
    assert agent.deferred == [later]  # kept in A
    assert manager.engine.raise_event(agent, go)  # B: no rule for it, stays kept
    assert agent.deferred == [later] and host.take() == []
    assert manager.engine.raise_event(agent, go)  # C: handled on entering
    assert agent.deferred == []
    assert host.take() == [("ping", 0, TO_OTHERS, None, 0)]
    assert state(manager, 0) == "A"
    # not kept in B: dropped there
    assert manager.engine.raise_event(agent, go)
    deliver(manager, 0, msg("later", 0, 0))
    assert agent.deferred == []


class _EnterHelping:
    """A decision that breaks its script's contract: it enters a state not declared for it."""

    def options(self, ctx: object) -> tuple[object, ...]:
        return ()

    def choose(self, ctx: object, options: tuple[object, ...]) -> object:
        return None

    def apply(self, ctx: object, options: tuple[object, ...], choice: object) -> object:
        return State("HELPING")


def test_a_decision_may_only_enter_the_states_the_script_declares(host: FakeHost):
    import dataclasses

    from protocols.catalog import default_catalog

    base = default_catalog()
    catalog = dataclasses.replace(base, decisions={**base.decisions, "resolution": _EnterHelping})
    manager = ProtocolManager(load("hcp"), 2, host, catalog=catalog)  # type: ignore[arg-type]
    to_blocked(manager, 1, job(1, (10.0, 0.0)))
    with pytest.raises(RuntimeError, match=r"M-resolution chose to enter HELPING.*\['WAITING'\]"):
        deliver(manager, 1, msg("blocked", 0, TO_ALL, job(0, (0.0, 0.0))))
