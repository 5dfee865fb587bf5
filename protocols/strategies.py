"""The decision strategies (M-d actions) of the help-based protocol, as pluggable objects.

A decision has three parts, so that a learned policy can replace the choice alone:
``options`` lists what can be chosen, ``choose`` is the scripted policy (the paper's strategy),
and ``apply`` carries a choice out (sends messages, returns a state to enter instead of the
rule's next state, or STAY to cancel the transition). An external decider answers with a choice
from the same options, and ``apply`` validates it.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Protocol

from protocols.agent import Agent
from protocols.decisions import BlockedPeer, ChoiceShape, HelpRequest, Option, Reply
from protocols.host import Host
from protocols.messages import Job, Message
from protocols.model import Event, State


class _Stay:
    def __repr__(self) -> str:
        return "STAY"


STAY = _Stay()  # a decision's result meaning: no transition at all
Outcome = State | None | _Stay  # None: take the rule's next state

PriorityKey = Callable[[int, Job | None], tuple[float, ...]]


def by_index(robot: int, job: Job | None) -> tuple[float, ...]:
    return (robot,)


def by_object_size(robot: int, job: Job | None) -> tuple[float, ...]:
    return (-(job.n_required if job else 0), robot)


def by_discovery_time(robot: int, job: Job | None) -> tuple[float, ...]:
    return (job.found_tick if job else math.inf, robot)


PRIORITY_RULES: dict[str, PriorityKey] = {
    "index": by_index,
    "object-size": by_object_size,
    "discovery-time": by_discovery_time,
}
"""Total orders every robot agrees on; a lower key is a higher priority, ties by robot index."""


@dataclass
class DecisionContext:
    """What a decision sees: the robot, the world services, the trigger and related messages.

    ``batch`` holds the other messages of the trigger's kind the robot could consider now (the
    rest of this tick's delivery and its deferred messages); a decision removes what it consumes
    with ``consume``.
    """

    agent: Agent
    host: Host
    event: Event
    message: Message | None
    job: Job | None
    batch: list[Message]
    priority: PriorityKey
    consume: Callable[[Message], None]
    defer: Callable[[Message], None]


class Decision(Protocol):
    """``options`` are ranked by the rule's own preference; ``choose`` is the rule's choice,
    ``shape`` says what a choice is (checked by the decision point before ``apply``),
    ``describe`` gives the options as typed values for a decider.

    A decision whose choice depends on where things are (it ranks by distance) also defines
    ``alternatives(ctx, options)``: every choice ``choose`` makes for some placement of the
    robots and objects. ``protocols verify``, whose world has no geometry, branches over them;
    without it, ``choose`` must depend on the protocol's state alone.

    ``reads_blocked_peers`` says what of ``memory.blocked_peers`` the decision reads, so that
    ``protocols verify`` may store less of it: ``"none"``; ``"above"``, only the robots of
    higher priority than the deciding robot (whatever it does with the others, the outcome is
    the same); a decision without the attribute counts as reading all of it.
    """

    shape: ChoiceShape

    def options(self, ctx: DecisionContext) -> tuple[object, ...]: ...

    def choose(self, ctx: DecisionContext, options: tuple[object, ...]) -> object: ...

    def describe(self, ctx: DecisionContext, options: tuple[object, ...]) -> tuple[Option, ...]: ...

    def needed(self, ctx: DecisionContext) -> int: ...

    def apply(
        self, ctx: DecisionContext, options: tuple[object, ...], choice: object
    ) -> Outcome: ...


def _dist(a: tuple[float, float], b: tuple[float, float]) -> float:
    return math.hypot(a[0] - b[0], a[1] - b[1])


class OfferHelp:
    """M-offer-help: reply to the nearest requester among the received help requests.

    Options: the help messages (the trigger and the deferred ones), nearest requester's object
    first (ties by sender, then arrival). Choice: the index of the request to answer, or None to
    decline (the trigger stays deferred and the robot stays where it is; the requester's wait
    timeout covers a request nobody answers).
    """

    shape = ChoiceShape.INDEX_OR_NONE
    may_enter: frozenset[str] = frozenset()  # it takes its rule's next state or stays (STAY)
    sends: frozenset[str] = frozenset({"reply"})  # declared in the script: 'decision ... sends'
    reads_blocked_peers = "none"

    def options(self, ctx: DecisionContext) -> tuple[object, ...]:
        me = ctx.agent.robot
        found = [ctx.message] if ctx.message is not None else []
        found += [m for m in ctx.batch if m.sender != me]
        found = [m for m in found if m.job is not None]
        here = ctx.host.position(me)
        ranked = sorted(
            range(len(found)),
            key=lambda i: (_dist(here, _job_location(found[i])), found[i].sender, i),
        )
        return tuple(found[i] for i in ranked)

    def choose(self, ctx: DecisionContext, options: tuple[object, ...]) -> object:
        return 0 if options else None

    def alternatives(self, ctx: DecisionContext, options: tuple[object, ...]) -> tuple[object, ...]:
        """The first request about each object: any object may be the nearest one."""
        if not options:
            return (None,)
        first: dict[int, int] = {}
        for i, o in enumerate(options):
            first.setdefault(_job(_msg(o)).object_id, i)
        return tuple(first.values())

    def needed(self, ctx: DecisionContext) -> int:
        return 0

    def describe(self, ctx: DecisionContext, options: tuple[object, ...]) -> tuple[Option, ...]:
        return _about_jobs(HelpRequest, options)

    def apply(self, ctx: DecisionContext, options: tuple[object, ...], choice: object) -> Outcome:
        if ctx.message is not None:
            ctx.defer(ctx.message)
        if choice is None:
            return STAY
        chosen = _msg(options[_index(choice, len(options), "M-offer-help")])
        ctx.consume(chosen)
        job = chosen.job
        ctx.agent.memory.offered = job
        ctx.host.send(ctx.agent.robot, chosen.sender, "reply", job)
        return None


class SelectPartner:
    """M-select-partner: accept the nearest n - i replies, reject the others.

    n = n_required - 1 helpers are needed, i have been accepted. Options: the replies about the
    robot's own job (the trigger and the others available now), repeats from partners and from
    one sender left out, nearest helper first (ties by sender). Choice: a tuple of distinct
    option indices to accept (at most n - i; fewer, or none, keeps the robot waiting for more).
    Carrying it out consumes every reply available now: the chosen are accepted, every other
    sender is rejected once (replies about another job too), repeats from partners are ignored.
    """

    shape = ChoiceShape.SUBSET
    may_enter: frozenset[str] = frozenset()  # it always takes its rule's next state
    sends: frozenset[str] = frozenset({"accept", "reject"})
    reads_blocked_peers = "none"

    def options(self, ctx: DecisionContext) -> tuple[object, ...]:
        memory = ctx.agent.memory
        fresh: list[Message] = []
        for m in _replies(ctx):
            if m.sender in memory.partners or any(f.sender == m.sender for f in fresh):
                continue
            if memory.job is None or m.job is None or m.job.object_id != memory.job.object_id:
                continue
            fresh.append(m)
        job = memory.job
        if job is None:
            return tuple(fresh)
        fresh.sort(key=lambda m: (_dist(_sender_position(m), job.location), m.sender))
        return tuple(fresh)

    def needed(self, ctx: DecisionContext) -> int:
        job = ctx.agent.memory.job
        return 0 if job is None else max(0, job.n_required - 1 - len(ctx.agent.memory.partners))

    def choose(self, ctx: DecisionContext, options: tuple[object, ...]) -> object:
        if ctx.agent.memory.job is None:
            return ()
        return tuple(range(min(self.needed(ctx), len(options))))

    def alternatives(self, ctx: DecisionContext, options: tuple[object, ...]) -> tuple[object, ...]:
        """Every set of as many replies as ``choose`` takes: each sender (one reply each) may be
        among the nearest."""
        if ctx.agent.memory.job is None:
            return ((),)
        k = min(self.needed(ctx), len(options))
        return tuple(itertools.combinations(range(len(options)), k))

    def describe(self, ctx: DecisionContext, options: tuple[object, ...]) -> tuple[Option, ...]:
        return _about_jobs(Reply, options)

    def apply(self, ctx: DecisionContext, options: tuple[object, ...], choice: object) -> Outcome:
        memory = ctx.agent.memory
        chosen = {id(_msg(options[i])) for i in choice}  # type: ignore[attr-defined]
        replies = _replies(ctx)
        for m in ctx.batch:
            ctx.consume(m)
        rejected: set[int] = set()
        for m in replies:
            if id(m) in chosen:
                memory.partners.append(m.sender)
                ctx.host.send(
                    ctx.agent.robot, m.sender, "accept", memory.job, slot=len(memory.partners)
                )
            elif m.sender not in memory.partners and m.sender not in rejected:
                rejected.add(m.sender)
                ctx.host.send(ctx.agent.robot, m.sender, "reject", m.job)
        return None


class Resolution:
    """M-resolution: if I am the highest-priority blocked robot, go back to WAITING; else offer
    help (send reply) to the highest-priority one, once per stay in BLOCKED.

    Options: the blocked robots this one knows of (itself, the sender of the trigger, and the
    robots whose isblocked/blocked it has heard), highest priority first, as ``(robot, job)``
    pairs. Choice: the index of the robot to help; choosing itself means "I am the one to be
    helped".
    """

    shape = ChoiceShape.INDEX
    may_enter: frozenset[str] = frozenset({"WAITING"})  # the highest blocked robot waits again
    sends: frozenset[str] = frozenset({"reply"})
    # the robot itself is an option, so a peer of lower priority is never the first one
    reads_blocked_peers = "above"

    def options(self, ctx: DecisionContext) -> tuple[object, ...]:
        agent = ctx.agent
        known: dict[int, Job | None] = dict(agent.memory.blocked_peers)
        if ctx.message is not None:
            known[ctx.message.sender] = ctx.message.job
        known[agent.robot] = agent.memory.job
        pairs = sorted(known.items())
        return tuple(sorted(pairs, key=lambda p: ctx.priority(*p)))

    def needed(self, ctx: DecisionContext) -> int:
        return 0

    def choose(self, ctx: DecisionContext, options: tuple[object, ...]) -> object:
        return 0

    def describe(self, ctx: DecisionContext, options: tuple[object, ...]) -> tuple[Option, ...]:
        out = []
        for o in options:
            robot, job = _pair(o)
            out.append(
                BlockedPeer(
                    robot,
                    job.object_id if job else -1,
                    job.location if job else ctx.host.position(robot),
                    job.n_required if job else 0,
                    robot == ctx.agent.robot,
                )
            )
        return tuple(out)

    def apply(self, ctx: DecisionContext, options: tuple[object, ...], choice: object) -> Outcome:
        robot, job = _pair(options[_index(choice, len(options), "M-resolution")])
        agent = ctx.agent
        if robot == agent.robot:
            return State("WAITING")
        if robot not in agent.memory.replied_while_blocked and job is not None:
            agent.memory.replied_while_blocked.add(robot)
            agent.memory.offered = job
            ctx.host.send(agent.robot, robot, "reply", job)
        return None


def _about_jobs(
    kind: type[HelpRequest] | type[Reply], options: tuple[object, ...]
) -> tuple[Option, ...]:
    """Message options as typed values: sender, its job's object, where the sender was, when."""
    out: list[Option] = []
    for o in options:
        m = _msg(o)
        job = _job(m)
        out.append(
            kind(
                m.sender,
                job.object_id,
                job.location,
                job.n_required,
                _sender_position(m),
                m.sent_tick,
            )
        )
    return tuple(out)


def _replies(ctx: DecisionContext) -> list[Message]:
    return ([ctx.message] if ctx.message is not None else []) + list(ctx.batch)


def _index(choice: object, n: int, who: str, alternative: str = "") -> int:
    if isinstance(choice, bool) or not isinstance(choice, int) or not 0 <= choice < n:
        valid = f"an option index in 0..{n - 1}" if n else "no option index (there are none)"
        extra = f" {alternative}" if alternative else ""
        raise ValueError(f"{who}: choice must be {valid}{extra}, got {choice!r}")
    return choice


def _job(m: Message) -> Job:
    if m.job is None:
        raise TypeError(f"message {m.id} ({m.kind}) carries no job")
    return m.job


def _msg(option: object) -> Message:
    if not isinstance(option, Message):
        raise TypeError(f"expected a Message option, got {option!r}")
    return option


def _pair(option: object) -> tuple[int, Job | None]:
    if not (isinstance(option, tuple) and len(option) == 2 and isinstance(option[0], int)):
        raise TypeError(f"expected a (robot, job) option, got {option!r}")
    return option[0], option[1]


def _job_location(m: Message) -> tuple[float, float]:
    return m.job.location if m.job else (math.inf, math.inf)


def _sender_position(m: Message) -> tuple[float, float]:
    return m.position if m.position else (math.inf, math.inf)


DECISIONS: dict[str, Callable[[], Decision]] = {
    "offer-help": OfferHelp,
    "select-partner": SelectPartner,
    "resolution": Resolution,
}
