"""Decision points and the deciders that answer them.

A decision point is raised where a rule's action is a decision (``M-d``) or where a world's
functional module chooses (a sweep's next cell, a velocity). The engine always asks the decider
bound to the point's (robot, module): the scripted decider takes the paper's choice, which every
point carries as ``scripted``; a :data:`LEARNED` binding hands the point out of the engine (its
step generators yield it) and resumes with the choice that comes back. Options are typed values,
ranked by the rule's own preference (``options[0]`` is what the rule would pick first).
"""

from __future__ import annotations

import enum
from collections.abc import Callable
from dataclasses import dataclass
from typing import Protocol

Position = tuple[float, float]


@dataclass(frozen=True, slots=True)
class HelpRequest:
    """An option of M-offer-help: a robot asking for help with its object."""

    requester: int
    object_id: int
    location: Position
    n_required: int
    requester_position: Position  # where the requester was when it asked
    sent_tick: int


@dataclass(frozen=True, slots=True)
class Reply:
    """An option of M-select-partner: a robot offering to help with this robot's object."""

    helper: int
    object_id: int
    location: Position  # the object's
    n_required: int
    helper_position: Position  # where the helper was when it replied
    sent_tick: int


@dataclass(frozen=True, slots=True)
class BlockedPeer:
    """An option of M-resolution: a blocked robot (possibly the deciding robot itself) and its
    object (``object_id`` -1 when it told none)."""

    robot: int
    object_id: int
    location: Position
    n_required: int
    is_self: bool


@dataclass(frozen=True, slots=True)
class Place:
    """An option of a world's own choice of where to go next (a search module's next cell)."""

    index: int
    location: Position


Option = HelpRequest | Reply | BlockedPeer | Place


class ChoiceShape(enum.Enum):
    """What a decision's choice is."""

    INDEX = "an option index"
    INDEX_OR_NONE = "an option index, or None to decline"
    SUBSET = "a tuple of distinct option indices, at most `needed` of them"


@dataclass(frozen=True, slots=True)
class DecisionPoint:
    """One decision a robot's module has to take now.

    ``kind`` names the decision (``offer-help``, ``select-partner``, ``resolution`` or a world's
    own kinds); ``choice`` rules: offer-help takes an option index or None (decline);
    select-partner a tuple of distinct option indices, at most ``needed`` of them (fewer, even
    none, means the robot keeps waiting for more replies); resolution an option index (itself:
    "I am the one to be helped"). ``scripted`` is the paper's choice.
    """

    robot: int
    module: str
    kind: str
    tick: int
    options: tuple[Option, ...]
    scripted: object
    shape: ChoiceShape = ChoiceShape.INDEX
    needed: int = 0  # SUBSET: the most indices a choice may hold

    def check(self, choice: object) -> None:
        """Raise ValueError, naming what is valid, unless ``choice`` fits this point."""
        n, who = len(self.options), f"M-{self.kind}"
        if self.shape is ChoiceShape.SUBSET:
            if not isinstance(choice, tuple) or len(set(choice)) != len(choice):
                raise ValueError(
                    f"{who}: choice must be a tuple of distinct option indices, got {choice!r}"
                )
            for c in choice:
                _check_index(c, n, who)
            if len(choice) > self.needed:
                raise ValueError(
                    f"{who}: {len(choice)} accepted but only {self.needed} helpers are needed"
                )
        elif self.shape is ChoiceShape.INDEX_OR_NONE:
            if choice is not None:
                _check_index(choice, n, who, " or None to decline")
        else:
            _check_index(choice, n, who)


def _check_index(choice: object, n: int, who: str, alternative: str = "") -> None:
    if isinstance(choice, bool) or not isinstance(choice, int) or not 0 <= choice < n:
        valid = f"an option index in 0..{n - 1}" if n else "no option index (there are none)"
        raise ValueError(f"{who}: choice must be {valid}{alternative}, got {choice!r}")


class Decider(Protocol):
    """Answers decision points in-process (a script, a fixed policy, a test's stand-in)."""

    def decide(self, point: DecisionPoint) -> object: ...


class ScriptedDecider:
    """The paper's strategies: every point already carries their choice."""

    def decide(self, point: DecisionPoint) -> object:
        return point.scripted


class FunctionDecider:
    """A decider from a function ``point -> choice``."""

    def __init__(self, fn: Callable[[DecisionPoint], object]) -> None:
        self.fn = fn

    def decide(self, point: DecisionPoint) -> object:
        return self.fn(point)


class _Learned:
    def __repr__(self) -> str:
        return "LEARNED"


LEARNED = _Learned()
"""A binding whose decisions leave the engine: its step generators yield the point and resume
with the choice sent back (the environment's action)."""

SCRIPTED = ScriptedDecider()

Binding = Decider | _Learned
