"""The transitions of the abstract system: one robot handling one event through the real engine,
or one step of the abstract world.

A state key is ``(homes, needs, robots, delivered, channels, timers)``: the scene, each robot's
:meth:`~protocols.verify.world.Codec.robot_key`, which objects are delivered, the in-flight
messages as sorted ``(sender, receiver, queue)`` triples, and each robot's timer barrier (see
:meth:`System._barrier`; the timed variant has its clocks in that sixth place: see ``timed``).
Transitions (each has a *class*, the unit of the fairness assumption, see ``properties``):

- ``deliver s r``: robot r receives the oldest message from s still in flight (channels are
  FIFO per pair, as the env's fixed latency makes them; different pairs interleave freely, which
  also covers a robot handling several messages of one tick together: a decision that picks
  among them picks what one of these orders gives);
- ``cond r``: robot r raises its conditions in the env's order (``CONDITIONS``); the first that
  holds and fires a rule wins, as in a tick of the env. A timeout may hold once every message
  that was in flight when r's timer started has been delivered (untimed: its length is not
  modelled beyond exceeding the message latency), so it branches;
- ``arrive r``: r reaches where its behaviour takes it (job, home, resume point);
- ``sweep r``: a sweeping r senses an object left lying, of any subarea (D-large-object if
  n > 1 else D-small-object), or, with none left in its own subarea and the object of its
  own find it gave up not lying either (it resumes where it sensed it), finishes its sweep;
- ``transport o``: n_o carrying robots have reached o: it arrives at its destination.
"""

from __future__ import annotations

import itertools
from collections.abc import Iterator
from dataclasses import dataclass
from typing import Any

from protocols.agent import Agent
from protocols.engine import Firing
from protocols.errors import ScriptError
from protocols.model import COMMITTED_BEHAVIOURS, CONDITION_ORDER, EventKind, Location
from protocols.protocol_set import ProtocolSet, Script
from protocols.verify.step import (
    R_ARRIVED,
    R_BLOCKED,
    R_JOB,
    R_LEFT,
    R_OFFERED,
    R_PARTNERS,
    R_RANK,
    R_STATE,
    R_SWEPT,
    SENSED,
    Stepper,
)
from protocols.verify.world import MsgKey, RobotKey, Scene, least_renaming, permute, rename_objects

CONDITIONS = CONDITION_ORDER
"""The condition events the abstract world raises, in the env's order within a tick."""
TIMEOUTS = frozenset({"wait-timeout", "blocked-timeout"})


def restarts_timer(f: Firing) -> bool:
    """Whether the robot's timer counts afresh after firing ``f``: it entered a state (another
    one, or its own again) or fired a timeout (the env's ``CooperationModule.elapsed``)."""
    return f.state != f.next_state or f.reentered or f.event[2:] in TIMEOUTS


Key = tuple[Any, ...]  # (homes, needs, robots, delivered, channels, timers)
__all__ = ["R_JOB", "R_OFFERED", "R_PARTNERS", "R_STATE", "System", "permute"]


@dataclass
class Transition:
    cls: tuple[object, ...]  # fairness class, e.g. ("deliver", 0, 1)
    robot: int  # the robot that acts (-1: an object's transport)
    what: tuple[Any, ...]  # the operation: ("msg", s, r, head), ("cond", r, name), ...
    key: Key  # the next state (not canonical)
    firings: tuple[Firing, ...] = ()
    sent: tuple[MsgKey, ...] = ()
    undeclared: tuple[str, ...] = ()  # sends no declaration allows
    fate: str = ""  # a message no rule took: kept or dropped
    flag: str = ""  # the timed property this step breaks (see ``protocols.verify.timed``)

    @property
    def label(self) -> str:
        """What happened, e.g. "R-help from 0", "arrives", "senses o1" (for tables)."""
        w = self.what
        kind = w[0]
        if kind == "msg":
            if self.fate:
                return f"R-{w[3][0]} from {w[1]} reaches {w[2]}: no rule there, {self.fate}"
            return f"R-{w[3][0]} from {w[1]}"
        if kind == "cond":
            return f"C-{w[2]}"
        if kind == "sense":
            return f"senses o{w[2]}"
        if kind == "deliver-o":
            return f"o{w[1]} delivered"
        return {"arrive": "arrives", "swept": "finishes its sweep", "tick": "time passes"}[kind]


@dataclass(frozen=True)
class Info:
    """Robot r's part of a state as the world sees it: the conditions it has a rule for,
    where it goes, the object it is committed to (to-job or carry) and carries, and its
    journey and sweep."""

    rk: RobotKey
    needs: tuple[int, ...]
    robot: int
    conds: tuple[str, ...]
    conds_waiting: tuple[str, ...]  # the same while it waits at its job's object for its group
    dest: tuple[object, ...] | None
    committed: int | None
    carrying: int | None
    arrived: bool
    swept: bool
    sweeping: bool
    approaching: bool  # on its way to its job's object, own or another's (approach may fail)


Op = tuple[tuple[object, ...], int, tuple[Any, ...]]  # fairness class, robot, what to do


class System:
    """The script's default protocol set run by ``n_robots`` robots in the abstract world.

    The world's facts (who is committed to which object, who has arrived, what is in flight)
    are read off the state key; a robot's reaction to an event is the real engine's
    (:class:`~protocols.verify.step.Stepper`, which runs it once per distinct situation)."""

    def __init__(
        self,
        script: Script,
        n_robots: int,
        approach_failures: bool = False,
        symmetry: str = "rank",
        memo: bool = True,
        relevance: bool = True,
        objects: bool | None = None,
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
        # "rank" (the default) and "min" reduce by renaming; "none" keeps every renaming apart
        if symmetry not in ("rank", "min", "none"):
            raise ValueError(f"symmetry must be rank, min or none, got {symmetry!r}")
        self.symmetry = symmetry
        # objects: rename interchangeable objects of a scene (same subarea and n) too; by
        # default with any symmetry reduction (``symmetry="none"`` renames nothing)
        if objects is not None and not isinstance(objects, bool):
            raise ValueError(f"objects must be a bool or None, got {objects!r}")
        self.objects = symmetry != "none" if objects is None else objects
        self._groups: dict[
            tuple[tuple[int, ...], tuple[int, ...]], tuple[tuple[int, ...], ...]
        ] = {}
        # relevance: store of each robot's blocked peers only what its decisions read
        # (``Codec.robot_key``); False keeps them all (to test the reduction against)
        self.stepper = Stepper(self.protocol, n_robots, memo, relevance)
        # what the stored states leave out, which changes their count (not a verdict)
        self.reductions = {"symmetry": symmetry, "objects": self.objects, "relevance": relevance}
        self.behaviour = self.stepper.behaviour
        self.codec = self.stepper.codec
        identity = self._identity = tuple(range(n_robots))
        # every step keeps the ranks, so with "rank" only initial states need renaming (and,
        # with interchangeable objects, a step may need its objects renamed)
        self.steps_canonical = symmetry == "rank" and not self.objects
        self.perms = list(itertools.permutations(identity)) if symmetry == "min" else [identity]
        self._info: dict[int, Info] = {}
        self._last_infos: tuple[Key | None, list[Info]] = (None, [])
        self._last_ranks: tuple[tuple[RobotKey, ...] | None, tuple[int, ...]] = (None, ())
        table = self.protocol.table
        self.timed_states = frozenset(
            st.name for st, row in table.items() if any(e.name in TIMEOUTS for e in row)
        )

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

    # -- states ------------------------------------------------------------------------------
    def initial(self, scene: Scene, ranks: tuple[int, ...]) -> Key:
        """Every robot in the initial state, nothing found, nothing in flight."""
        make = self.codec.robot_key
        robots = [
            self.stepper.intern(make(Agent(r, self.protocol), ranks[r], False, False, ranks=ranks))
            for r in range(self.n)
        ]
        nothing = ((),) * self.n
        return (scene.homes, scene.needs, tuple(robots), (False,) * len(scene.homes), (), nothing)

    def initial_canonical(self, scene: Scene, ranks: tuple[int, ...]) -> Key:
        """The canonical initial state; with a symmetry reduction its objects are also listed
        in (subarea, n) order: nothing refers to an object yet, so that renames them."""
        key = self.canonical(self.initial(scene, ranks))
        if self.symmetry == "none":
            return key
        objects = sorted(zip(key[0], key[1], strict=True))
        return (tuple(h for h, _ in objects), tuple(n for _, n in objects), *key[2:])

    def blank_timing(self, key: Key) -> Any:
        """The sixth part of a state whose first five are ``key``, with no timer started (no
        barrier): a robot's timers as they are at the start of an episode."""
        return ((),) * self.n

    def canonical(self, key: Key) -> Key:
        """One key for all renamings of the robots (symmetry reduction: robots are
        interchangeable once their priority rank travels with them)."""
        return self.canonical_with(key)[0]

    def canonical_with(self, key: Key) -> tuple[Key, tuple[int, ...]]:
        """The canonical key and the renaming p (robot r becomes p[r]) that gives it: the
        robots renamed (:meth:`canonical_robots_with`), then, with ``objects``, the
        interchangeable objects (:meth:`canonical_objects`)."""
        key, p = self.canonical_robots_with(key)
        return (self.canonical_objects(key) if self.objects else key), p

    def canonical_robots_with(self, key: Key) -> tuple[Key, tuple[int, ...]]:
        """``key`` with its robots renamed, and the renaming p (robot r becomes p[r]).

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

    def object_groups(self, key: Key) -> tuple[tuple[int, ...], ...]:
        """The groups of two or more interchangeable objects of ``key``'s scene (the same
        subarea and n), each ascending."""
        scene = (key[0], key[1])
        found = self._groups.get(scene)
        if found is None:
            kinds: dict[tuple[int, int], list[int]] = {}
            for o, kind in enumerate(zip(*scene, strict=True)):
                kinds.setdefault(kind, []).append(o)
            found = self._groups[scene] = tuple(tuple(g) for g in kinds.values() if len(g) > 1)
        return found

    def canonical_objects(self, key: Key) -> Key:
        """``key`` with its interchangeable objects renamed to the one form all renamings of
        them share (robot keys interned)."""
        groups = self.object_groups(key)
        if not groups:
            return key
        s = least_renaming(key, groups)
        if s is None:
            return key
        out = rename_objects(key, s)
        intern = self.stepper.intern
        return (*out[:2], tuple(intern(rk) for rk in out[2]), *out[3:])

    # -- world facts, read off a key -----------------------------------------------------------
    def info(self, needs: tuple[int, ...], r: int, rk: RobotKey) -> Info:
        """What the world needs to know of robot r (cached per robot key; the key is checked
        by identity, so an entry never stands for another key)."""
        found = self._info.get(id(rk)) if self.stepper.memo else None
        if found is not None and found.rk is rk and found.needs is needs and found.robot == r:
            return found
        b = self.behaviour[rk[R_STATE]]
        job = rk[R_JOB]
        committed = job[0] if job is not None and b in COMMITTED_BEHAVIOURS else None
        found = Info(
            rk=rk,
            needs=needs,
            robot=r,
            conds=self.stepper.conditions(needs, r, rk),
            conds_waiting=self.stepper.conditions(needs, r, rk, True)
            if self.stepper.reads_waiting
            else (),
            dest=self.stepper.dest(rk),
            committed=committed,
            carrying=committed if b == "carry" else None,
            arrived=bool(rk[R_ARRIVED]),
            swept=bool(rk[R_SWEPT]),
            sweeping=b == "sweep" and not rk[R_SWEPT],
            approaching=job is not None and b == "to-job",
        )
        self._info[id(rk)] = found
        return found

    def holds(self, key: Key, r: int, name: str) -> bool | None:
        """Whether condition ``name`` holds for robot r; None: it may or may not (branch)."""
        return self._holds(key, self.infos(key), r, name)

    def _holds(self, key: Key, infos: list[Info], r: int, name: str) -> bool | None:
        me = infos[r]
        job = me.rk[R_JOB]
        if name == "subarea-searched":
            return me.swept
        if name == "at-home":
            return me.dest == ("home",) and me.arrived
        if name == "at-resume-point":
            # it counts as there once no robot still works on a job it left (the behaviour
            # ``to-resume``): its reject is on its way to them, the object still theirs
            return me.dest == ("resume",) and me.arrived and not self._left_job_held(key, infos, r)
        if name in ("partners-arrived", "group-complete"):
            if job is None:
                return False
            obj = job[0]
            if key[3][obj]:
                return False  # a delivered object has no group to form (nothing to grasp)
            return self.group_complete(key, infos, obj)
        if name == "delivered":
            return job is not None and bool(key[3][job[0]])
        if name == "approach-failed":
            return None if self.approach_failures and me.approaching and not me.arrived else False
        # the timeouts exceed the message latency: one expires only once every message that
        # was in flight when the robot's timer started has been delivered
        return None if not key[5][r] else False

    def _left_job_held(self, key: Key, infos: list[Info], r: int) -> bool:
        """Whether another robot is committed to a job robot r owns, its object not delivered."""
        for x in infos:
            job = x.rk[R_JOB]
            if x.robot != r and x.committed is not None and job[1] == r and not key[3][job[0]]:
                return True
        return False

    def waiting(self, key: Key, infos: list[Info], r: int) -> bool:
        """Whether robot r stands at its job's object waiting for its group (the guard
        ``not-waiting-at-job``): committed to it, arrived, and fewer than n_i committed robots
        there. False whenever the script has no guard that reads it (one memo entry, not two)."""
        me = infos[r]
        obj = me.committed
        if obj is None or not me.arrived or not self.stepper.reads_waiting:
            return False
        return not self.group_complete(key, infos, obj)

    def group_complete(self, key: Key, infos: list[Info], obj: int) -> bool:
        """Whether n_i of the robots committed to object ``obj`` have arrived at it."""
        return sum(1 for x in infos if x.arrived and x.committed == obj) >= key[1][obj]

    # -- transitions ---------------------------------------------------------------------------
    def successors(self, key: Key) -> Iterator[Transition]:
        for op in self.enabled(key):
            yield from self.run(key, op)

    def enabled(self, key: Key) -> list[Op]:
        """What may happen next in ``key``, in a fixed order: deliveries (by channel),
        conditions, journeys and sweeps (by robot), transports (by object)."""
        infos = self.infos(key)
        ops: list[Op] = [(("deliver", s, r), r, ("msg", s, r, q[0])) for s, r, q in key[4]]
        for r in range(self.n):
            ops += self.cond_ops(key, infos, r)
        return ops + self.world_ops(key, infos)

    def infos(self, key: Key) -> list[Info]:
        """Every robot's :class:`Info` in ``key`` (the last key's kept: a state's operations
        and steps ask for the same key, the same object, over and over)."""
        last, found = self._last_infos
        if key is last and self.stepper.memo:
            return found
        needs = key[1]
        found = [self.info(needs, r, rk) for r, rk in enumerate(key[2])]
        self._last_infos = (key, found)
        return found

    def cond_ops(self, key: Key, infos: list[Info], r: int) -> list[Op]:
        """Robot r's conditions that may be raised now: in the env's order, each that holds
        (or may) and has a rule whose guard passes; one that surely holds ends the list."""
        ops: list[Op] = []
        me = infos[r]
        names = me.conds_waiting if self.waiting(key, infos, r) else me.conds
        for name in names:
            h = self._holds(key, infos, r, name)
            if h is False:
                continue
            ops.append((("cond", r), r, ("cond", r, name)))
            if h is True:
                break
        return ops

    def world_ops(self, key: Key, infos: list[Info]) -> list[Op]:
        """Journeys and sweeps (by robot), then transports (by object)."""
        homes, needs, _, delivered = key[:4]
        ops: list[Op] = []
        lying: list[int] | None = None  # objects neither delivered nor claimed
        for r, inf in enumerate(infos):
            if not inf.arrived and inf.dest is not None:
                ops.append((("arrive", r), r, ("arrive", r)))
            if inf.sweeping:
                if lying is None:
                    claimed = {x.committed for x in infos if x.committed is not None}
                    lying = [o for o in range(len(homes)) if not delivered[o] and o not in claimed]
                # it may sense any object left lying (one across its subarea's border too),
                # and finishes its sweep once none is left in its own subarea, nor the object
                # it gave up (it resumes where it sensed that one)
                for o in lying:
                    ops.append((("sweep", r), r, ("sense", r, o)))
                if not any(homes[o] == r or o == inf.rk[R_LEFT] for o in lying):
                    ops.append((("sweep", r), r, ("swept", r)))
        for o, n in enumerate(needs):
            if not delivered[o] and sum(1 for x in infos if x.arrived and x.carrying == o) >= n:
                ops.append((("transport", o), -1, ("deliver-o", o)))
        return ops

    def run(self, key: Key, op: Op) -> list[Transition]:
        """The transitions ``op`` makes from ``key``: one, or one per way the robot's decisions
        can go (none: a condition no rule took)."""
        return [self._barrier(key, op, t) for t in self.step(key, op)]

    def _barrier(self, key: Key, op: Op, t: Transition) -> Transition:
        """``t`` with the messages each robot's timer waits for (key[5]): per robot, how many
        messages at the head of each (sender, receiver) queue were in flight when its timer
        started (its state has a timeout rule, and it entered that state or fired a timeout).
        A delivery takes one off its queue for everyone; a robot whose timer starts waits for
        everything in flight after its step."""
        barrier = key[5]
        what = t.what
        if what[0] == "msg" and any(barrier):
            pair = (what[1], what[2])
            barrier = tuple(_pop(b, pair) if b else b for b in barrier)
        r = t.robot
        if r >= 0 and t.firings:
            state = t.key[2][r][R_STATE]
            if state not in self.timed_states:
                mine: tuple[tuple[int, int, int], ...] = ()
            elif state != key[2][r][R_STATE] or any(restarts_timer(f) for f in t.firings):
                mine = tuple((s, q, len(queue)) for s, q, queue in t.key[4])
            else:
                mine = barrier[r]
            barrier = (*barrier[:r], mine, *barrier[r + 1 :])
        t.key = (*t.key[:5], barrier)
        return t

    def step(self, key: Key, op: Op) -> list[Transition]:
        """:meth:`run` without the timers' part of the key (the next keys have five parts)."""
        cls, robot, what = op
        homes, needs, robots, delivered, channels = key[:5]
        kind = what[0]
        if kind in ("arrive", "swept"):
            rk = robots[robot]
            slot = R_ARRIVED if kind == "arrive" else R_SWEPT
            new = (*rk[:slot], True, *rk[slot + 1 :])
            if self.codec.forgets_peers(rk[R_STATE], new[R_SWEPT]):
                new = (*new[:R_BLOCKED], (), *new[R_BLOCKED + 1 :])  # never read again
            new = self.stepper.intern(new)
            nxt = (homes, needs, _replace(robots, robot, new), delivered, channels)
            return [Transition(cls, robot, what, nxt)]
        if kind == "deliver-o":
            o = what[1]
            done = (*delivered[:o], True, *delivered[o + 1 :])
            # a delivered object is no longer one to find again
            robots = tuple(
                self.stepper.intern((*rk[:R_LEFT], None)) if rk[R_LEFT] == o else rk
                for rk in robots
            )
            return [Transition(cls, robot, what, (homes, needs, robots, done, channels))]
        last, ranks = self._last_ranks
        if robots is not last:
            ranks = tuple(rk[R_RANK] for rk in robots)
            self._last_ranks = (robots, ranks)
        pop: tuple[int, int] | None = None
        if kind == "msg":
            pop = (what[1], what[2])
            ev: tuple[Any, ...] = ("msg", what[3])
        elif kind == "cond":
            ev = ("cond", what[2])
        else:
            ev = ("sense", what[2])
        out = []
        waiting = self.waiting(key, self.infos(key), robot)
        for o in self.stepper.step(needs, ranks, robot, robots[robot], ev, waiting):
            if kind == "cond" and not o.firings:
                continue
            nxt = (
                homes,
                needs,
                _replace(robots, robot, o.robot_key),
                delivered,
                _channels(channels, pop, o.sent),
            )
            out.append(Transition(cls, robot, what, nxt, o.firings, o.sent, o.undeclared, o.fate))
        return out


def _pop(barrier: tuple[tuple[int, int, int], ...], pair: tuple[int, int]) -> Any:
    """A robot's barrier after the head of ``pair``'s queue is delivered."""
    s0, r0 = pair
    for s, r, _ in barrier:
        if s == s0 and r == r0:
            break
    else:
        return barrier  # it waits for nothing of that queue
    return tuple(
        (s, r, n - 1 if (s, r) == pair else n) for s, r, n in barrier if (s, r) != pair or n > 1
    )


def _replace(robots: tuple[RobotKey, ...], r: int, rk: RobotKey) -> tuple[RobotKey, ...]:
    return (*robots[:r], rk, *robots[r + 1 :])


def _channels(
    channels: tuple[tuple[int, int, tuple[MsgKey, ...]], ...],
    pop: tuple[int, int] | None,
    sent: tuple[MsgKey, ...],
) -> tuple[tuple[int, int, tuple[MsgKey, ...]], ...]:
    """The in-flight messages after taking the head of ``pop`` and sending ``sent``: sorted
    ``(sender, receiver, queue)`` triples, empty queues left out."""
    if not sent:
        if pop is None:
            return channels
        out = []
        for s, r, q in channels:
            if (s, r) == pop:
                if len(q) > 1:
                    out.append((s, r, q[1:]))
            else:
                out.append((s, r, q))
        return tuple(out)
    queues = {(s, r): list(q) for s, r, q in channels}
    if pop is not None:
        queues[pop].pop(0)
    for m in sent:
        queues.setdefault((m[1], m[2]), []).append(m)
    return tuple(sorted((s, r, tuple(q)) for (s, r), q in queues.items() if q))
