"""Typed values of the paper's agent model R = (S, E, A, T).

A rule is ``Rule(state, event, action, next_state)`` in the paper's order. Names are parsed into
these values once, when a script is read; the engine works on their integer indices.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass


class EventKind(enum.Enum):
    """The three kinds of input event the paper names."""

    SENSED = "D"  # D-x: a result sensed, e.g. D-large-object
    RECEIVED = "R"  # R-m: a message m received, e.g. R-help
    CONDITION = "C"  # C-c: a condition satisfied, e.g. C-wait-timeout


class ActionKind(enum.Enum):
    """The kinds of action the paper names, plus the empty action ``-``."""

    SEND = "S"  # S-m: send message m
    DECIDE = "M"  # M-d: make decision d (a named strategy)
    COMMAND = "command"  # a physical or internal command, e.g. grasp, enqueue help
    NONE = "-"


class Address(enum.Enum):
    """To whom a plain ``S-m`` action sends its message."""

    ALL = "all"  # every robot, the sender included
    OTHERS = "others"  # every robot but the sender
    SENDER = "sender"  # the sender of the message that triggered the rule


BEHAVIOURS: dict[str, str] = {
    "sweep": "search the robot's own subarea (the search module's sweep); it senses objects",
    "to-job": "go to its place around its job's object and stay there (committed to the job)",
    "carry": "go to its place, grasp, and move with the object (committed to the job)",
    "to-resume": "go back to the point of its own subarea where its sweep stopped; it is there "
    "(C-at-resume-point) once no other robot is committed to a job it owns, one it has left",
    "to-home": "go to the home point of its own subarea and stay there",
    "stand": "stand still (awaiting an answer)",
}
"""What a state may make a robot do in the world (``behaviour NAME for STATES``): a world that
runs scripts (the OST environment, the verifier's abstract world) implements each of these."""

COMMITTED_BEHAVIOURS = frozenset({"to-job", "carry"})
"""Behaviours in which a robot is committed to its job's object (it counts in its group)."""


class Fate(enum.Enum):
    """What happens to a message event that has no rule in the robot's current state."""

    DROP = "drop"
    KEEP = "keep"  # deferred, re-raised on entering a state that has a rule for it


@dataclass(frozen=True, slots=True)
class Location:
    """Where a construct was written: file, 1-based line and column."""

    file: str
    line: int
    column: int

    def __str__(self) -> str:
        return f"{self.file}:{self.line}:{self.column}"


@dataclass(frozen=True, slots=True, eq=False)
class State:
    name: str

    # States are dict keys on the engine's hot path: hash the (cached) hash of the name only.
    def __eq__(self, other: object) -> bool:
        return self is other or (isinstance(other, State) and other.name == self.name)

    def __hash__(self) -> int:
        return hash(self.name)

    def __str__(self) -> str:
        return self.name


@dataclass(frozen=True, slots=True, eq=False)
class Event:
    kind: EventKind
    name: str  # without the kind prefix: "large-object" for D-large-object

    # Events are looked up in every robot's rule table each tick: keep hashing cheap.
    def __eq__(self, other: object) -> bool:
        return self is other or (
            isinstance(other, Event) and other.name == self.name and other.kind is self.kind
        )

    def __hash__(self) -> int:
        return hash(self.name)

    @property
    def label(self) -> str:
        return f"{self.kind.value}-{self.name}"

    def __str__(self) -> str:
        return self.label

    @classmethod
    def parse(cls, text: str) -> Event:
        """Parse ``D-x``, ``R-m`` or ``C-c``; raise ValueError otherwise."""
        prefix, sep, rest = text.partition("-")
        kinds = {k.value: k for k in EventKind}
        if not sep or not rest or prefix not in kinds:
            raise ValueError(f"event {text!r} must start with D-, R- or C- followed by a name")
        return cls(kinds[prefix], rest)


@dataclass(frozen=True, slots=True)
class Action:
    kind: ActionKind
    name: str  # "help" for S-help, "offer-help" for M-offer-help, "grasp", "" for "-"

    @property
    def label(self) -> str:
        if self.kind is ActionKind.NONE:
            return "-"
        if self.kind is ActionKind.COMMAND:
            return self.name
        return f"{self.kind.value}-{self.name}"

    def __str__(self) -> str:
        return self.label

    @classmethod
    def parse(cls, text: str) -> Action:
        """Parse ``-``, ``S-m``, ``M-d`` or a command name (words joined by single spaces)."""
        text = " ".join(text.split())
        if text == "-":
            return cls(ActionKind.NONE, "")
        prefix, sep, rest = text.partition("-")
        if sep and rest and prefix == "S":
            return cls(ActionKind.SEND, rest)
        if sep and rest and prefix == "M":
            return cls(ActionKind.DECIDE, rest)
        return cls(ActionKind.COMMAND, text)


NONE_ACTION = Action(ActionKind.NONE, "")


@dataclass(frozen=True, slots=True)
class Rule:
    """One transition ``(state, event, action, next_state)``; ``next_state`` None means ``-``.

    ``state`` is one concrete state: a rule written for a state set is expanded into one Rule per
    member. ``written_state`` keeps the state expression as the script wrote it, ``label`` the
    rule's name (``H1``), ``module`` the functional module that owns it, and ``guard`` the named
    condition that must hold for it to fire (rules sharing (state, event) are tried in order).
    """

    state: State
    event: Event
    action: Action
    next_state: State | None
    module: str
    label: str
    written_state: str
    location: Location
    guard: str | None = None  # a named condition; guarded rules are tried in written order

    def __str__(self) -> str:
        nxt = self.next_state.name if self.next_state else "-"
        return f"({self.state}, {self.event}, {self.action}, {nxt})"


CONDITION_ORDER = (
    "subarea-searched",
    "at-home",
    "at-resume-point",
    "partners-arrived",
    "group-complete",
    "delivered",
    "approach-failed",
    "wait-timeout",
    "blocked-timeout",
)
"""The condition events a world raises, in the order it checks them within a tick (the env's
and the verifier's abstract world's)."""
