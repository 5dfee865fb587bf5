"""One robot handling one event through the real engine, remembered.

The engine's step is deterministic in what it reads: the robot's own part of the state (its
:meth:`~protocols.verify.world.Codec.robot_key`: FSA state, deferred messages, memory, sweep
finished, arrived), the event, the scene's n_i (jobs carry them), and the robots' priority
ranks (M-resolution compares them). Every other input is fixed in the abstract world: the
position of everything is one point and the clock stands at 0. So each distinct
``(needs, ranks, robot, robot key, event)`` is run through :class:`~protocols.engine.Engine`
once and its outcomes (the robot's next key, the messages it sent, the rules it fired) reused
wherever the explorer meets that combination again. Nothing here decides what a rule does:
a miss restores an agent from the key and lets the engine fire.

The one input the abstract world cannot fix is geometry: a decision that ranks by distance
defines ``alternatives`` (every choice some placement gives), and each step is run once per
combination of its decisions' alternatives, so one event may have several outcomes.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from protocols.agent import Agent
from protocols.catalog import GROUP_GUARDS, default_catalog
from protocols.decisions import Option
from protocols.engine import Engine, Firing
from protocols.messages import Job
from protocols.model import (
    COMMITTED_BEHAVIOURS,
    CONDITION_ORDER,
    ActionKind,
    Event,
    EventKind,
)
from protocols.protocol_set import ProtocolSet
from protocols.strategies import Decision, DecisionContext
from protocols.strategies import Outcome as Chosen
from protocols.verify.world import (
    AbstractHost,
    Codec,
    JobKey,
    MsgKey,
    RobotKey,
    Scene,
    job_key,
    receivers,
)

SENSED = ("large-object", "small-object")
R_STATE, R_DEFERRED, R_JOB, R_SLOT, R_PARTNERS, R_OFFERED, R_BLOCKED, R_REPLIED = range(8)
R_RANK, R_SWEPT, R_ARRIVED, R_LEFT = 8, 9, 10, 11

EventKey = tuple[Any, ...]  # ("msg", MsgKey) | ("cond", name) | ("sense", object)


@dataclass(frozen=True)
class Outcome:
    """What one engine step did: the robot's next key (``arrived`` cleared when its
    destination changed), the messages sent (one per receiver), the rules fired, and the
    message kinds sent that no fired rule declares."""

    robot_key: RobotKey
    sent: tuple[MsgKey, ...]
    firings: tuple[Firing, ...]
    undeclared: tuple[str, ...]
    fate: str  # a message no rule took: "kept" or "dropped"; else ""


class Stepper:
    """The engine, one scratch agent per robot, and the memo of their steps."""

    def __init__(
        self, protocol: ProtocolSet, n_robots: int, memo: bool = True, relevance: bool = True
    ) -> None:
        self.protocol = protocol
        self.memo = memo  # False: the engine runs on every step (to test the memo against)
        self.n = n_robots
        self.behaviour = {s.name: b for s, b in protocol.behaviours.items()}
        self.scene = Scene(n_robots, (), ())
        self.host = AbstractHost(self.scene)
        catalog = default_catalog()
        # what the decisions read of memory.blocked_peers (the catalog's commands, guards and
        # effects never read it: only ``_learn`` writes it), see ``Codec.robot_key``
        reads = {n: getattr(f, "reads_blocked_peers", "all") for n, f in catalog.decisions.items()}
        self.peers_above = relevance and set(reads.values()) <= {"none", "above"}
        unread = _unread_once_swept(protocol, reads) if relevance else frozenset()
        self.codec = Codec(self.scene, protocol, self.peers_above, unread)
        self.ranks = list(range(n_robots))
        branching = {n: _branching(f, self) for n, f in catalog.decisions.items()}
        self.engine = Engine(
            dataclasses.replace(catalog, decisions=branching), self.host, self._priority, True
        )
        # the choices of the step being run: taken from ``_script`` while it lasts, then the
        # first alternative, noting how many there were (``_widths``)
        self._script: list[int] = []
        self._widths: list[int] = []
        self.agents = [Agent(r, protocol) for r in range(n_robots)]
        self._rules = {r.label: r for r in protocol.rules}
        # whether a guard reads the robot's group (see ``conditions``)
        self.reads_waiting = any(r.guard in GROUP_GUARDS for r in protocol.rules)
        self._cond_events = {n: Event(EventKind.CONDITION, n) for n in CONDITION_ORDER}
        self._memo: dict[tuple[Any, ...], tuple[Outcome, ...]] = {}
        self._conds: dict[tuple[Any, ...], tuple[str, ...]] = {}
        self._interned: dict[RobotKey, RobotKey] = {}
        self.misses = 0

    def _priority(self, robot: int, job: Job | None) -> tuple[float, ...]:
        return (self.ranks[robot],)

    def intern(self, key: RobotKey) -> RobotKey:
        """One tuple per distinct robot key: states share them, and equal keys compare by
        identity first."""
        return self._interned.setdefault(key, key)

    def dest(self, rk: RobotKey) -> tuple[object, ...] | None:
        """Where the robot's behaviour takes it (None: nowhere)."""
        b = self.behaviour[rk[R_STATE]]
        if b in COMMITTED_BEHAVIOURS:
            job = rk[R_JOB]
            return None if job is None else ("job", job[0])
        if b == "to-home":
            return ("home",)
        if b == "to-resume":
            return ("resume",)
        return None

    def _load(
        self,
        needs: tuple[int, ...],
        ranks: tuple[int, ...],
        r: int,
        rk: RobotKey,
        waiting: bool = False,
    ) -> Agent:
        if self.scene.needs != needs:
            self.scene = Scene(self.n, self.scene.homes, needs)
            self.codec.scene = self.host.scene = self.scene
        self.ranks[:] = ranks
        agent = self.agents[r]
        self.codec.restore(agent, rk)
        self.host.swept[r] = rk[R_SWEPT]
        self.host.waiting[r] = waiting
        return agent

    def conditions(
        self, needs: tuple[int, ...], r: int, rk: RobotKey, waiting: bool = False
    ) -> tuple[str, ...]:
        """The conditions (in the env's order) for which robot r has a rule whose guard passes
        now (``waiting``: whether it stands at its job's object waiting for its group, the one
        world fact a guard reads beyond the robot's key); whether each holds is the world's to
        say."""
        found = self._conds.get((needs, r, rk, waiting)) if self.memo else None
        if found is None:
            agent = self._load(needs, tuple(self.ranks), r, rk, waiting)
            guards = self.engine.catalog.guards
            names = []
            for name in CONDITION_ORDER:
                rules = agent.row.get(self._cond_events[name])
                host = self.host
                if rules and any(x.guard is None or guards[x.guard](agent, host) for x in rules):
                    names.append(name)
            found = self._conds[(needs, r, rk, waiting)] = tuple(names)
        return found

    def step(
        self,
        needs: tuple[int, ...],
        ranks: tuple[int, ...],
        r: int,
        rk: RobotKey,
        ev: EventKey,
        waiting: bool = False,
    ) -> tuple[Outcome, ...]:
        """Robot r, whose key is ``rk``, handles ``ev`` (``waiting``: as in :meth:`conditions`):
        one outcome per way its decisions can go (a decision that ranks by distance may pick
        any of its ``alternatives``; the engine runs on a miss, once per combination)."""
        memo_key = (needs, ranks, r, rk, ev, waiting)
        found = self._memo.get(memo_key) if self.memo else None
        if found is not None:
            return found
        outcomes: dict[tuple[RobotKey, tuple[MsgKey, ...]], Outcome] = {}
        todo: list[list[int]] = [[]]
        while todo:
            script = todo.pop()
            out, widths = self._run(needs, ranks, r, rk, ev, waiting, script)
            outcomes.setdefault((out.robot_key, out.sent), out)
            for i in range(len(script), len(widths)):
                for j in range(1, widths[i]):
                    todo.append(script + [0] * (i - len(script)) + [j])
        result = tuple(outcomes.values())
        self._memo[memo_key] = result
        return result

    def choice(self, alternatives: tuple[object, ...]) -> object:
        """The alternative the step being run takes at its next decision."""
        i = len(self._widths)
        self._widths.append(len(alternatives))
        return alternatives[self._script[i] if i < len(self._script) else 0]

    def _run(
        self,
        needs: tuple[int, ...],
        ranks: tuple[int, ...],
        r: int,
        rk: RobotKey,
        ev: EventKey,
        waiting: bool,
        script: list[int],
    ) -> tuple[Outcome, list[int]]:
        self.misses += 1
        self._script, self._widths = script, []
        agent = self._load(needs, ranks, r, rk, waiting)
        engine, host = self.engine, self.host
        start = len(engine.firings)
        host.outbox.clear()
        before = self.dest(rk)
        fate = ""
        if ev[0] == "msg":
            head: MsgKey = ev[1]
            fate = "kept" if engine.received(head[0]) in agent.keep_here else "dropped"
            engine.deliver(agent, [self.codec.message(head)])
        elif ev[0] == "cond":
            engine.raise_event(agent, self._cond_events[ev[1]])
        else:  # "sense": robot r senses object ev[1]
            job = self.codec.found(ev[1], r)
            name = SENSED[0] if job.n_required > 1 else SENSED[1]
            engine.raise_event(agent, Event(EventKind.SENSED, name), job)
        firings = tuple(engine.firings[start:])
        del engine.firings[start:]
        sent: list[MsgKey] = []
        for sender, receiver, kind, about, slot in host.outbox:
            jk: JobKey | None = None if about is None else (about.object_id, about.owner)
            for to in receivers(sender, receiver, self.n):
                sent.append((kind, sender, to, jk, slot))
        now = job_key(agent.memory.job)
        left = left_after(self.behaviour[rk[R_STATE]], r, rk[R_JOB], rk[R_LEFT], now)
        key = self.codec.robot_key(agent, rk[R_RANK], rk[R_SWEPT], rk[R_ARRIVED], left, ranks=ranks)
        if self.dest(key) != before:
            # a new destination: the journey starts again
            key = (*key[:R_ARRIVED], False, *key[R_ARRIVED + 1 :])
        allowed: set[str] = set()
        for f in firings:
            rule = self._rules.get(f.rule)
            if rule is not None:
                allowed |= self.protocol.sends_of(rule)
        undeclared = tuple(sorted({m[0] for m in sent} - allowed))
        fate = fate if not firings else ""
        out = Outcome(self.intern(key), tuple(sent), firings, undeclared, fate)
        return out, self._widths


def _unread_once_swept(protocol: ProtocolSet, reads: dict[str, str]) -> frozenset[str]:
    """The states from which no rule whose decision reads ``blocked_peers`` can be reached
    without sensing an object: the abstract world raises no sense event for a robot that has
    finished its sweep, so such a robot's peers are never read again. Every rule counts,
    whatever its guard, with every state its decision may enter (an over-approximation of
    where the robot can go, so the set is safe)."""
    readers = {
        r.state.name
        for r in protocol.rules
        if r.action.kind is ActionKind.DECIDE and reads.get(r.action.name, "all") != "none"
    }
    into: dict[str, set[str]] = {}
    for r in protocol.rules:
        if r.event.kind is not EventKind.SENSED:
            for t in protocol.enters(r):
                into.setdefault(t.name, set()).add(r.state.name)
    reach = set(readers)
    todo = list(readers)
    while todo:
        for s in into.get(todo.pop(), ()):
            if s not in reach:
                reach.add(s)
                todo.append(s)
    return frozenset(s.name for s in protocol.states) - reach


def left_after(
    behaviour: str, robot: int, job: JobKey | None, left: int | None, now: JobKey | None
) -> int | None:
    """The object of its own find ``robot`` has given up, after a step that took its job from
    ``job`` (held in a state of ``behaviour``) to ``now``: an owner that leaves its job before
    carrying (H18: a BLOCKED requester accepted as a helper) leaves its object lying where it
    sensed it, which is where it will resume its sweep; finding it again ends that."""
    held = behaviour in COMMITTED_BEHAVIOURS and behaviour != "carry"
    if held and job is not None and job[1] == robot and now != job:
        return job[0]
    if left is not None and now == (left, robot):
        return None
    return left


class _Branching:
    """A decision whose ``choose`` is the stepper's pick among its ``alternatives``."""

    def __init__(self, inner: Decision, stepper: Stepper) -> None:
        self.inner = inner
        self.stepper = stepper
        self.shape = inner.shape

    def options(self, ctx: DecisionContext) -> tuple[object, ...]:
        return self.inner.options(ctx)

    def choose(self, ctx: DecisionContext, options: tuple[object, ...]) -> object:
        alternatives = getattr(self.inner, "alternatives", None)
        if alternatives is None:
            return self.inner.choose(ctx, options)
        return self.stepper.choice(tuple(alternatives(ctx, options)))

    def describe(self, ctx: DecisionContext, options: tuple[object, ...]) -> tuple[Option, ...]:
        return self.inner.describe(ctx, options)

    def needed(self, ctx: DecisionContext) -> int:
        return self.inner.needed(ctx)

    def apply(self, ctx: DecisionContext, options: tuple[object, ...], choice: object) -> Chosen:
        return self.inner.apply(ctx, options, choice)


def _branching(factory: Callable[[], Decision], stepper: Stepper) -> Callable[[], Decision]:
    return lambda: _Branching(factory(), stepper)
