"""The message channel: reliable broadcast and point-to-point delivery after a fixed latency.

Every message passes through one function, :meth:`Channel._route`, on its way to a receiver's
inbox; loss, extra delay, duplication and a range limit belong there, and no caller changes.
Messages are delivered in send order; a broadcast is copied to each receiver in index order.
"""

from __future__ import annotations

from collections import Counter, deque

from protocols.messages import TO_ALL, TO_OTHERS, Job, Message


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
        return tuple(self._in_flight)

    def deliver(self, tick: int) -> list[list[Message]]:
        """Inboxes of the messages due at ``tick``, per robot, in send order.

        The returned lists are reused on the next call: handle them before delivering again.
        """
        for inbox in self._inboxes:
            inbox.clear()
        due = tick - self.latency
        flight = self._in_flight
        while flight and flight[0].sent_tick <= due:
            message = flight.popleft()
            if message.receiver >= 0:
                self._route(message, message.receiver)
                continue
            for robot in range(self.n_robots):
                if robot != message.sender or message.receiver == TO_ALL:
                    self._route(message, robot)
        return self._inboxes

    def _route(self, message: Message, receiver: int) -> None:
        self._inboxes[receiver].append(message)
