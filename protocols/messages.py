"""What robots tell each other: jobs (found objects) and messages about them."""

from __future__ import annotations

from dataclasses import dataclass

TO_OTHERS = -1  # broadcast to every robot but the sender
TO_ALL = -2  # broadcast to every robot, the sender included


@dataclass(frozen=True, slots=True)
class Job:
    """An object a robot has found and committed to: what a help request is about."""

    object_id: int
    location: tuple[float, float]
    n_required: int
    owner: int  # the robot that found it and leads the group
    found_tick: int


@dataclass(frozen=True, slots=True)
class Message:
    """One message. ``receiver`` is a robot index, TO_OTHERS or TO_ALL.

    ``position`` is the sender's position when it sent the message (replies are ranked by it);
    ``slot`` is the place around the object an ``accept`` assigns to the helper.
    """

    id: int
    kind: str
    sender: int
    receiver: int
    sent_tick: int
    job: Job | None = None
    position: tuple[float, float] | None = None
    slot: int = 0
