"""The message channel: reliable broadcast and point-to-point delivery after a fixed latency.

Every message passes through one function, :meth:`Channel._route`, on its way to a receiver's
inbox; loss, extra delay, duplication and a range limit belong there, and no caller changes.
Messages are delivered in send order; a broadcast is copied to each receiver in index order.

A :class:`Schedule` (``Channel.schedule``, None by default) may hold a due copy back for later
ticks: a replay of a recorded message order (``ost_env.message_schedule``). Held copies stay
in flight, and each (sender, receiver) pair stays first in, first out: a copy waits behind a
held one of its pair.
"""

from __future__ import annotations

from collections import Counter, deque
from dataclasses import replace
from typing import Protocol

from protocols.messages import TO_ALL, TO_OTHERS, Job, Message


class Schedule(Protocol):
    def admit(self, message: Message, receiver: int, tick: int) -> bool:
        """Whether the copy of ``message`` for ``receiver``, due at ``tick``, reaches it now
        (True: it is delivered; False: it is asked again next tick)."""
        ...


class Channel:
    """Carries :class:`~protocols.messages.Message` values between ``n_robots`` robots."""

    def __init__(self, n_robots: int, latency: int = 1, record: bool = False) -> None:
        if latency < 1:
            raise ValueError(f"latency must be >= 1 tick, got {latency}")
        self.n_robots = n_robots
        self.latency = latency
        self.record = record
        self.log: list[Message] = []
        self.sent_by_kind: Counter[str] = Counter()
        self._in_flight: deque[Message] = deque()
        self._next_id = 0
        self._inboxes: list[list[Message]] = [[] for _ in range(n_robots)]
        self.schedule: Schedule | None = None
        self._held: list[tuple[Message, int]] = []  # (message, receiver), oldest first
        self._waiting: set[tuple[int, int]] = set()  # pairs with a copy held this tick

    def send(
        self,
        sender: int,
        receiver: int,
        kind: str,
        tick: int,
        position: tuple[float, float] | None = None,
        job: Job | None = None,
        slot: int = 0,
    ) -> Message:
        """Queue a message sent at ``tick``; it is delivered at ``tick + latency``."""
        if receiver not in (TO_ALL, TO_OTHERS) and not 0 <= receiver < self.n_robots:
            raise ValueError(
                f"receiver must be a robot 0..{self.n_robots - 1}, TO_ALL or "
                f"TO_OTHERS, got {receiver}"
            )
        message = Message(self._next_id, kind, sender, receiver, tick, job, position, slot)
        self._next_id += 1
        self._in_flight.append(message)
        self.sent_by_kind[kind] += 1
        if self.record:
            self.log.append(message)
        return message

    @property
    def in_flight(self) -> tuple[Message, ...]:
        """Messages not yet delivered, oldest first; a copy a schedule holds is listed as a
        message to its one receiver."""
        if not self._held:
            return tuple(self._in_flight)
        held = tuple(replace(m, receiver=r) for m, r in self._held)
        return held + tuple(self._in_flight)

    @property
    def held(self) -> tuple[tuple[Message, int], ...]:
        """The copies a schedule holds, as (message, receiver), oldest first."""
        return tuple(self._held)

    def deliver(self, tick: int) -> list[list[Message]]:
        """Inboxes of the messages due at ``tick``, per robot, in send order.

        The returned lists are reused on the next call: handle them before delivering again.
        """
        for inbox in self._inboxes:
            inbox.clear()
        self._waiting.clear()
        if self._held:
            held, self._held = self._held, []
            for message, receiver in held:
                self._route(message, receiver, tick)
        due = tick - self.latency
        flight = self._in_flight
        while flight and flight[0].sent_tick <= due:
            message = flight.popleft()
            if message.receiver >= 0:
                self._route(message, message.receiver, tick)
                continue
            for robot in range(self.n_robots):
                if robot != message.sender or message.receiver == TO_ALL:
                    self._route(message, robot, tick)
        return self._inboxes

    def _route(self, message: Message, receiver: int, tick: int) -> None:
        schedule = self.schedule
        if schedule is not None:
            pair = (message.sender, receiver)
            if pair in self._waiting or not schedule.admit(message, receiver, tick):
                self._waiting.add(pair)
                self._held.append((message, receiver))
                return
        self._inboxes[receiver].append(message)
