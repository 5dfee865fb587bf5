"""What the protocol layer needs from the world it runs in, and nothing more.

The OST environment implements :class:`Host`; tests implement it with a fake world. This keeps
``protocols`` free of physics: it never sees pymunk, only positions, jobs and messages.
"""

from __future__ import annotations

from typing import Protocol

from protocols.messages import Job


class Host(Protocol):
    """The services a robot's modules use: its clock, its position, the radio and its hands."""

    @property
    def tick(self) -> int:
        """The current tick."""
        ...

    def position(self, robot: int) -> tuple[float, float]:
        """Where ``robot`` is now."""
        ...

    def send(
        self, sender: int, receiver: int, kind: str, job: Job | None = None, slot: int = 0
    ) -> None:
        """Put a message on the channel (``receiver``: a robot, TO_OTHERS or TO_ALL)."""
        ...

    def grasp(self, robot: int, job: Job) -> None:
        """Commit ``robot`` to handling ``job``'s object: go to it and hold it."""
        ...

    def release(self, robot: int) -> None:
        """Let go of whatever ``robot`` holds."""
        ...

    def subarea_unfinished(self, robot: int) -> bool:
        """Whether ``robot`` still has part of its own subarea to search."""
        ...

    def waiting_at_job(self, robot: int) -> bool:
        """Whether ``robot`` stands at its job's object waiting for its group: it is committed
        to that object (going to it or carrying it), has reached it since it committed, and
        fewer than n_i of the robots committed to it are there."""
        ...
