"""One robot's run-time protocol state: its FSA state, deferred messages and memory."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field

from protocols.decisions import DecisionPoint
from protocols.messages import Job, Message
from protocols.model import Event, Rule, State
from protocols.protocol_set import ProtocolSet


@dataclass
class Memory:
    """What a robot's cooperation module remembers between events.

    ``job``: the object it is committed to (its own find, or the one it was accepted to help);
    ``slot``: its place around that object (0 for the owner); ``partners``: helpers it accepted
    for its own job; ``offered``: the job it replied to and awaits an answer for;
    ``blocked_peers``: robots that said they are blocked (isblocked/blocked), with their job,
    forgotten when any other message from them arrives; ``replied_while_blocked``: robots this
    one offered help to by deadlock resolution since it last entered BLOCKED.
    """

    job: Job | None = None
    slot: int = 0
    partners: list[int] = field(default_factory=list)
    offered: Job | None = None
    blocked_peers: dict[int, Job | None] = field(default_factory=dict)
    replied_while_blocked: set[int] = field(default_factory=set)


class Agent:
    """A robot's FSA: the active protocol set, the current state and what depends on it.

    ``row`` caches ``protocol.table[state]`` so that looking up a rule is one dict access.
    """

    __slots__ = (
        "deferred",
        "entered_tick",
        "keep_here",
        "last_rule",
        "memory",
        "pending",
        "protocol",
        "robot",
        "row",
        "state",
    )

    def __init__(self, robot: int, protocol: ProtocolSet, tick: int = 0) -> None:
        self.robot = robot
        self.protocol = protocol
        self.state = protocol.initial
        self.entered_tick = tick
        self.deferred: list[Message] = []
        self.memory = Memory()
        self.last_rule: Rule | None = None
        self.pending: DecisionPoint | None = None  # a learned decision it is paused on
        self.row: Mapping[Event, tuple[Rule, ...]] = {}
        self.keep_here: frozenset[Event] = frozenset()
        self.enter(protocol.initial, tick)

    def enter(self, state: State, tick: int) -> None:
        """Make ``state`` current (resetting the time in state) and refresh the caches."""
        self.state = state
        self.entered_tick = tick
        self.row = self.protocol.table.get(state, {})
        self.keep_here = frozenset(e for e, where in self.protocol.keep.items() if state in where)
        self.memory.replied_while_blocked.clear()

    def switch(self, protocol: ProtocolSet, tick: int) -> None:
        """Load another protocol set. The state is kept, with its time in state, when the new
        set has it; otherwise the robot starts the new set's initial state."""
        self.protocol = protocol
        if self.state in protocol.states:
            entered = self.entered_tick
            self.enter(self.state, tick)
            self.entered_tick = entered
        else:
            self.enter(protocol.initial, tick)

    def handles(self, event: Event) -> bool:
        """Whether a rule for ``event`` exists in the current state."""
        return event in self.row
