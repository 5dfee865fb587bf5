"""A recorded order of message deliveries, replayed in the env.

A trace of ``protocols verify`` lists, besides the rules fired and the messages sent, each
message's delivery (``"delivery"`` records), in an order the env's fixed latency need not make:
a reply that reaches its receiver after the receiver has moved on, say. A
:class:`MessageSchedule` made from those records holds messages back in the env's channel
(:attr:`ost_env.channel.Channel.schedule`) so that each reaches its receiver no earlier than
the trace has it: the k-th message from robot s to robot r waits until r has changed state as
many times as it had in the trace when that message reached it. Messages beyond the trace's
are not held. The env's timing is otherwise its own: where its robots change state in a
different order than the trace's, a message may wait for good (``Channel.held`` lists those).
"""

from __future__ import annotations

from collections import Counter, defaultdict
from collections.abc import Iterable, Mapping
from typing import TYPE_CHECKING, Any

from protocols.messages import Message

if TYPE_CHECKING:
    from ost_env.env import OSTParallelEnv


class MessageSchedule:
    """Per (sender, receiver) pair, how many state changes of the receiver must come before
    each of that pair's deliveries (``after[(s, r)][k]`` for the k-th)."""

    def __init__(self, after: Mapping[tuple[int, int], Iterable[int]]) -> None:
        self.after = {pair: tuple(counts) for pair, counts in after.items()}
        for (s, r), counts in self.after.items():
            if any(isinstance(c, bool) or not isinstance(c, int) or c < 0 for c in counts):
                raise ValueError(f"counts for pair ({s}, {r}) must be ints >= 0, got {counts}")
        self._env: OSTParallelEnv | None = None
        self._seen = 0
        self._changes: Counter[int] = Counter()
        self._delivered: Counter[tuple[int, int]] = Counter()

    @classmethod
    def from_records(cls, records: Iterable[Mapping[str, Any]]) -> MessageSchedule:
        """The schedule of a trace: its ``rule`` records count each robot's state changes,
        its ``delivery`` records give each pair's deliveries in order."""
        changes: Counter[int] = Counter()
        after: defaultdict[tuple[int, int], list[int]] = defaultdict(list)
        for rec in records:
            kind = rec.get("type")
            if kind == "rule" and rec["state"] != rec["next_state"]:
                changes[int(rec["robot"])] += 1
            elif kind == "delivery":
                receiver = int(rec["receiver"])
                after[(int(rec["sender"]), receiver)].append(changes[receiver])
        return cls(after)

    def attach(self, env: OSTParallelEnv) -> None:
        """Hold ``env``'s messages from now on; attach right after ``reset``, to an env built
        with ``record_trace=True`` (its fired rules give the state changes)."""
        if not env.config.record_trace:
            raise ValueError("a message schedule needs an env built with record_trace=True")
        if env.tick != 0:
            raise ValueError(
                f"attach the schedule right after reset (the env is at tick {env.tick})"
            )
        self._env = env
        self._seen = 0
        self._changes.clear()
        self._delivered.clear()
        env.channel.schedule = self

    def admit(self, message: Message, receiver: int, tick: int) -> bool:
        """Whether ``message`` reaches ``receiver`` now (see the module docstring)."""
        if self._env is None:
            raise RuntimeError("attach the schedule to an env before its messages are delivered")
        firings = self._env.manager.engine.firings
        for f in firings[self._seen :]:
            if f.state != f.next_state:
                self._changes[f.robot] += 1
        self._seen = len(firings)
        pair = (message.sender, receiver)
        k = self._delivered[pair]
        counts = self.after.get(pair, ())
        if k < len(counts) and self._changes[receiver] < counts[k]:
            return False
        self._delivered[pair] = k + 1
        return True
