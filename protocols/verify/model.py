"""The transitions of the abstract system: one robot handling one event through the real engine,
or one step of the abstract world.

A state key is ``(homes, needs, robots, delivered, channels)``: the scene, each robot's
:meth:`~protocols.verify.world.Codec.robot_key`, which objects are delivered, and the in-flight
messages as sorted ``(sender, receiver, queue)`` triples. Transitions (each has a *class*, the
unit of the fairness assumption, see ``properties``):

- ``deliver s r``: robot r receives the oldest message from s still in flight (channels are
  FIFO per pair, as the env's fixed latency makes them; different pairs interleave freely);
- ``cond r``: robot r raises its conditions in the env's order (``CONDITIONS``); the first that
  holds and fires a rule wins, as in a tick of the env. A timeout may hold at any moment when
  no message is in flight (untimed: its length is not modelled beyond exceeding the message
  latency), so it branches;
- ``arrive r``: r reaches where its behaviour takes it (job, home, resume point);
- ``sweep r``: a sweeping r senses an unclaimed object of its own subarea (D-large-object if
  n > 1 else D-small-object), or, with none left, finishes its sweep;
- ``transport o``: n_o carrying robots have reached o: it arrives at its destination.
"""

from __future__ import annotations

import itertools
from collections.abc import Iterator
from dataclasses import dataclass, field
from typing import Any

from protocols.agent import Agent
from protocols.catalog import default_catalog
from protocols.engine import Engine, Firing
from protocols.errors import ScriptError
from protocols.messages import Job
from protocols.model import COMMITTED_BEHAVIOURS, CONDITION_ORDER, Event, EventKind, Location
from protocols.protocol_set import ProtocolSet, Script
from protocols.verify.world import AbstractHost, Codec, JobKey, MsgKey, RobotKey, Scene, receivers

CONDITIONS = CONDITION_ORDER
"""The condition events the abstract world raises, in the env's order within a tick."""
TIMEOUTS = frozenset({"wait-timeout", "blocked-timeout"})
SENSED = ("large-object", "small-object")

Key = tuple[Any, ...]  # (homes, needs, robots, delivered, channels)
R_STATE, R_DEFERRED, R_JOB, R_SLOT, R_PARTNERS, R_OFFERED, R_BLOCKED, R_REPLIED = range(8)
R_RANK, R_SWEPT, R_ARRIVED = 8, 9, 10


@dataclass
class Transition:
    cls: tuple[object, ...]  # fairness class, e.g. ("deliver", 0, 1)
    robot: int  # the robot that acts (-1: an object's transport)
    label: str  # what happened, e.g. "R-help from 0", "arrive", "sweep senses o1"
    key: Key  # the next state (not canonical)
    firings: list[Firing] = field(default_factory=list)
    sent: list[MsgKey] = field(default_factory=list)
    undeclared: list[str] = field(default_factory=list)  # sends no declaration allows


class System:
    """The script's default protocol set run by ``n_robots`` robots in the abstract world."""

    def __init__(
        self,
        script: Script,
        n_robots: int,
        approach_failures: bool = False,
        symmetry: str = "rank",
    ) -> None:
        if len({name for _, name in script.assignment}) > 1:
            raise ScriptError.at(
                None,
                f"verify: {script.name} gives robots different protocol sets; only one "
                "protocol set for all robots is supported",
            )
        self.protocol: ProtocolSet = script.default
        self.n = n_robots
        self.approach_failures = approach_failures
        self._check(self.protocol)
        self.behaviour = {s.name: b for s, b in self.protocol.behaviours.items()}
        self.scene = Scene(n_robots, (), ())
        self.host = AbstractHost(self.scene)
        self.codec = Codec(self.scene, self.protocol)
        self.ranks = list(range(n_robots))
        self.engine = Engine(default_catalog(), self.host, self._priority, record=True)
        self.agents = [Agent(r, self.protocol) for r in range(n_robots)]
        self.arrived = [False] * n_robots
        self.delivered: list[bool] = []
        self.channels: dict[tuple[int, int], list[MsgKey]] = {}
        self.cond_events = {n: Event(EventKind.CONDITION, n) for n in CONDITIONS}
        # "rank" (the default) and "min" reduce by renaming; "none" keeps every renaming apart
        if symmetry not in ("rank", "min", "none"):
            raise ValueError(f"symmetry must be rank, min or none, got {symmetry!r}")
        self.symmetry = symmetry
        identity = self._identity = tuple(range(n_robots))
        self.perms = list(itertools.permutations(identity)) if symmetry == "min" else [identity]
        self._loaded: Key | None = None
        self._held: list[RobotKey] = [()] * n_robots  # the robot keys the agents hold now
        self._rules = {r.label: r for r in self.protocol.rules}

    def _check(self, ps: ProtocolSet) -> None:
        problems: list[tuple[Location | None, str]] = []
        for s in ps.states:
            if s not in ps.behaviours:
                at = ps.state_locations.get(s.name, ps.location)
                problems.append((at, f"state {s} declares no behaviour; verify needs one"))
        known = set(CONDITIONS) | set(SENSED)
        for e in sorted(ps.events, key=str):
            if e.kind is not EventKind.RECEIVED and e.name not in known:
                problems.append((ps.location, f"verify: the abstract world cannot raise {e}"))
        if problems:
            raise ScriptError(problems)

    def _priority(self, robot: int, job: Job | None) -> tuple[float, ...]:
        return (self.ranks[robot],)

    # -- states ------------------------------------------------------------------------------
    def initial(self, scene: Scene, ranks: tuple[int, ...]) -> Key:
        """Every robot in the initial state, nothing found, nothing in flight."""
        robots = [
            self.codec.robot_key(Agent(r, self.protocol), ranks[r], False, False)
            for r in range(self.n)
        ]
        return (scene.homes, scene.needs, tuple(robots), (False,) * len(scene.homes), ())

    def load(self, key: Key) -> None:
        """Make the agents and world facts those of ``key``; only robots whose part differs
        from what the agents hold now are restored."""
        if self._loaded is key:
            return
        homes, needs, robots, delivered, channels = key
        if self.scene.homes != homes or self.scene.needs != needs:
            self.scene = Scene(self.n, homes, needs)
            self.codec.scene = self.host.scene = self.scene
        held = self._held
        for r, rk in enumerate(robots):
            if held[r] is not rk and held[r] != rk:
                self.codec.restore(self.agents[r], rk)
                self.ranks[r] = rk[R_RANK]
                self.host.swept[r] = rk[R_SWEPT]
                self.arrived[r] = rk[R_ARRIVED]
                held[r] = rk
        self.delivered = list(delivered)
        self.channels = {(s, r): list(q) for s, r, q in channels}
        self._loaded = key

    def save(self) -> Key:
        robots = tuple(
            self.codec.robot_key(a, self.ranks[r], self.host.swept[r], self.arrived[r])
            for r, a in enumerate(self.agents)
        )
        channels = tuple(sorted((s, r, tuple(q)) for (s, r), q in self.channels.items() if q))
        return (self.scene.homes, self.scene.needs, robots, tuple(self.delivered), channels)

    def canonical(self, key: Key) -> Key:
        """One key for all renamings of the robots (symmetry reduction: robots are
        interchangeable once their priority rank travels with them)."""
        return self.canonical_with(key)[0]

    def canonical_with(self, key: Key) -> tuple[Key, tuple[int, ...]]:
        """The canonical key and the renaming p (robot r becomes p[r]) that gives it.

        The ranks are a permutation of 0..N-1, so renaming each robot to its rank picks one
        member of every class of renamings; the least key over all renamings (the textbook
        form, ``symmetry="min"``) gives the same classes and is kept to test that."""
        if self.symmetry == "rank":
            p = tuple(rk[R_RANK] for rk in key[2])
            if p == self._identity:
                return key, p  # ranks are kept by every step: only initial states rename
            return permute(key, p), p
        best = min((repr(k), k, p) for p in self.perms for k in (permute(key, p),))
        return best[1], best[2]

    # -- world facts ---------------------------------------------------------------------------
    def dest(self, r: int) -> tuple[object, ...] | None:
        b = self.behaviour[self.agents[r].state.name]
        job = self.agents[r].memory.job
        if b in COMMITTED_BEHAVIOURS:
            return None if job is None else ("job", job.object_id)
        return {"to-home": ("home",), "to-resume": ("resume",)}.get(b)

    def unclaimed(self, r: int) -> list[int]:
        claimed = {
            a.memory.job.object_id
            for a in self.agents
            if a.memory.job is not None and self.behaviour[a.state.name] in COMMITTED_BEHAVIOURS
        }
        return [
            o
            for o, h in enumerate(self.scene.homes)
            if h == r and not self.delivered[o] and o not in claimed
        ]

    def group_ready(self, obj: int) -> bool:
        count = 0
        for r, a in enumerate(self.agents):
            job = a.memory.job
            if (
                job is not None
                and job.object_id == obj
                and self.behaviour[a.state.name] in COMMITTED_BEHAVIOURS
                and self.arrived[r]
            ):
                count += 1
        return count >= self.scene.needs[obj]

    def holds(self, r: int, name: str) -> bool | None:
        """Whether condition ``name`` holds for robot r; None: it may or may not (branch)."""
        a = self.agents[r]
        job = a.memory.job
        if name == "subarea-searched":
            return self.host.swept[r]
        if name == "at-home":
            return self.dest(r) == ("home",) and self.arrived[r]
        if name == "at-resume-point":
            return self.dest(r) == ("resume",) and self.arrived[r]
        if name in ("partners-arrived", "group-complete"):
            return job is not None and self.group_ready(job.object_id)
        if name == "delivered":
            return job is not None and self.delivered[job.object_id]
        if name == "approach-failed":
            helper = job is not None and job.owner != r and self.behaviour[a.state.name] == "to-job"
            return None if self.approach_failures and helper and not self.arrived[r] else False
        # the timeouts: they exceed the message latency, so one expires only when every
        # message sent has been delivered (an assumption, stated in the README)
        return None if not any(self.channels.values()) else False

    # -- transitions ---------------------------------------------------------------------------
    def successors(self, key: Key) -> Iterator[Transition]:
        self.load(key)
        ops = self._enabled()  # read from the loaded state before anything runs
        for cls, robot, label, op in ops:
            t = self._run(key, cls, robot, label, op)
            if t.firings or op[0] != "cond":
                yield t

    def _enabled(self) -> list[tuple[tuple[object, ...], int, str, tuple[Any, ...]]]:
        ops: list[tuple[tuple[object, ...], int, str, tuple[Any, ...]]] = []
        for (s, r), q in sorted(self.channels.items()):
            if q:
                ops.append((("deliver", s, r), r, f"R-{q[0][0]} from {s}", ("msg", s, r)))
        for r in range(self.n):
            for name in self._conditions(r):
                ops.append((("cond", r), r, f"C-{name}", ("cond", r, name)))
        for r in range(self.n):
            if self.dest(r) is not None and not self.arrived[r]:
                ops.append((("arrive", r), r, "arrives", ("arrive", r)))
            if self.behaviour[self.agents[r].state.name] == "sweep" and not self.host.swept[r]:
                found = self.unclaimed(r)
                for o in found:
                    ops.append((("sweep", r), r, f"senses o{o}", ("sense", r, o)))
                if not found:
                    ops.append((("sweep", r), r, "finishes its sweep", ("swept", r)))
        for o, n in enumerate(self.scene.needs):
            if self.delivered[o]:
                continue
            carriers = [
                r
                for r, a in enumerate(self.agents)
                if a.memory.job is not None
                and a.memory.job.object_id == o
                and self.behaviour[a.state.name] == "carry"
                and self.arrived[r]
            ]
            if len(carriers) >= n:
                ops.append((("transport", o), -1, f"o{o} delivered", ("deliver-o", o)))
        return ops

    def _conditions(self, r: int) -> list[str]:
        """The conditions robot r may raise now: in the env's order, each that holds (or may)
        and has a rule whose guard passes; one that surely holds ends the list."""
        agent = self.agents[r]
        guards = self.engine.catalog.guards
        out = []
        for name in CONDITIONS:
            rules = agent.row.get(self.cond_events[name])
            if rules is None:
                continue
            h = self.holds(r, name)
            if h is False:
                continue
            if not any(x.guard is None or guards[x.guard](agent, self.host) for x in rules):
                continue
            out.append(name)
            if h is True:
                break
        return out

    def _run(
        self, key: Key, cls: tuple[object, ...], robot: int, label: str, op: tuple[Any, ...]
    ) -> Transition:
        self.load(key)
        self._loaded = None  # what follows changes the loaded state
        # one robot acts (or none: a transport); the engine changes no other robot's agent
        before = self.dest(robot) if robot >= 0 else None
        engine, host = self.engine, self.host
        start = len(engine.firings)
        host.outbox.clear()
        kind = op[0]
        if kind == "msg":
            s, r = op[1], op[2]
            head = self.channels[(s, r)].pop(0)
            agent = self.agents[r]
            fate = "kept" if engine.received(head[0]) in agent.keep_here else "dropped"
            engine.deliver(agent, [self.codec.message(head)])
            if len(engine.firings) == start:
                label = f"R-{head[0]} from {s} reaches {r}: no rule there, {fate}"
        elif kind == "cond":
            engine.raise_event(self.agents[op[1]], self.cond_events[op[2]])
        elif kind == "arrive":
            self.arrived[op[1]] = True
        elif kind == "sense":
            r, o = op[1], op[2]
            job = self.codec.found(o, r)
            name = SENSED[0] if job.n_required > 1 else SENSED[1]
            engine.raise_event(self.agents[r], Event(EventKind.SENSED, name), job)
        elif kind == "swept":
            self.host.swept[op[1]] = True
        elif kind == "deliver-o":
            self.delivered[op[1]] = True
        firings = engine.firings[start:]
        del engine.firings[start:]
        sent: list[MsgKey] = []
        for sender, receiver, k, about, slot in host.outbox:
            jk: JobKey | None = None if about is None else (about.object_id, about.owner)
            for to in receivers(sender, receiver, self.n):
                m = (k, sender, to, jk, slot)
                self.channels.setdefault((sender, to), []).append(m)
                sent.append(m)
        if robot >= 0 and self.dest(robot) != before:
            self.arrived[robot] = False  # a new destination: the journey starts again
        allowed = self._allowed(firings)
        undeclared = sorted({m[0] for m in sent} - allowed)
        held = self._held
        if robot >= 0:
            held[robot] = self.codec.robot_key(
                self.agents[robot], self.ranks[robot], self.host.swept[robot], self.arrived[robot]
            )
        channels = tuple(sorted((s, r, tuple(q)) for (s, r), q in self.channels.items() if q))
        scene = self.scene
        new = (scene.homes, scene.needs, tuple(held), tuple(self.delivered), channels)
        self._loaded = new
        return Transition(cls, robot, label, new, list(firings), sent, undeclared)

    def _allowed(self, firings: list[Firing]) -> set[str]:
        out: set[str] = set()
        for f in firings:
            rule = self._rules.get(f.rule)
            if rule is not None:
                out |= self.protocol.sends_of(rule)
        return out


def _p(p: tuple[int, ...], r: int) -> int:
    return p[r] if r >= 0 else r


def _pj(p: tuple[int, ...], j: JobKey | None) -> JobKey | None:
    return None if j is None else (j[0], p[j[1]])


def _pm(p: tuple[int, ...], m: MsgKey) -> MsgKey:
    return (m[0], p[m[1]], p[m[2]], _pj(p, m[3]), m[4])


def _pr(p: tuple[int, ...], k: RobotKey) -> RobotKey:
    return (
        k[R_STATE],
        tuple(_pm(p, m) for m in k[R_DEFERRED]),
        _pj(p, k[R_JOB]),
        k[R_SLOT],
        tuple(p[x] for x in k[R_PARTNERS]),
        _pj(p, k[R_OFFERED]),
        tuple(sorted((p[x], _pj(p, j)) for x, j in k[R_BLOCKED])),
        tuple(sorted(p[x] for x in k[R_REPLIED])),
        k[R_RANK],
        k[R_SWEPT],
        k[R_ARRIVED],
    )


def permute(key: Key, p: tuple[int, ...]) -> Key:
    """``key`` with robot r renamed p[r] everywhere."""
    homes, needs, robots, delivered, channels = key
    new: list[RobotKey] = [()] * len(p)
    for r, rk in enumerate(robots):
        new[p[r]] = _pr(p, rk)
    chans = tuple(sorted((p[s], p[r], tuple(_pm(p, m) for m in q)) for s, r, q in channels))
    return (tuple(p[h] for h in homes), needs, tuple(new), delivered, chans)
