"""The abstract world the verifier runs a script's robots in, and its states as values.

A system state is a tuple (hashable, so explored states are a set): per robot its FSA state,
deferred messages, memory, priority rank and world facts (sweep finished, arrived where its
behaviour takes it), per object whether it is delivered, the in-flight messages as one FIFO
queue per (sender, receiver) pair, and each robot's timer barrier. There is no geometry: every
robot stands at one point, and a journey (to a job, home, the resume point, the destination) is
one "arrive" step that may come at any later moment. Objects lie in the subarea of one robot
(the scene); a sweeping robot can sense any object left lying (robots sense across subarea
borders), and finishes its sweep only when none is left in its own subarea, nor the object
of its own find it gave up (it resumes its sweep where it sensed that object, so senses it
again there). A decision that
ranks by distance may take any choice some placement gives (its ``alternatives``).

The rule tables are not copied here: the real :class:`~protocols.engine.Engine`, with the
default catalog's commands, decisions, guards and effects, fires every rule against
:class:`AbstractHost`. This module only stores and restores what the engine works on.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass
from typing import Any

from protocols.agent import Agent
from protocols.messages import TO_ALL, TO_OTHERS, Job, Message
from protocols.protocol_set import ProtocolSet

ORIGIN = (0.0, 0.0)  # every position: the abstract world has no distances

JobKey = tuple[int, int]  # object, owner
MsgKey = tuple[str, int, int, JobKey | None, int]  # kind, sender, receiver robot, job, slot
RobotKey = tuple[Any, ...]  # see Codec.robot_key


@dataclass(frozen=True)
class Scene:
    """Where each object lies (the robot whose subarea holds it) and how many robots it needs."""

    n_robots: int
    homes: tuple[int, ...]
    needs: tuple[int, ...]

    def __str__(self) -> str:
        pairs = zip(self.homes, self.needs, strict=True)
        parts = [f"o{i}: n={n} in subarea {h}" for i, (h, n) in enumerate(pairs)]
        return f"N={self.n_robots}; " + ", ".join(parts)


class AbstractHost:
    """The :class:`~protocols.host.Host` of the abstract world: it records sends and grasps.

    ``outbox`` collects the messages sent while one transition runs (the explorer moves them
    onto the channel); ``swept`` tells the guard ``subarea-unfinished``, ``waiting`` (whether
    a robot stands at its job's object waiting for its group) the guard ``not-waiting-at-job``.
    """

    def __init__(self, scene: Scene) -> None:
        self.scene = scene
        self.tick = 0
        self.swept = [False] * scene.n_robots
        self.waiting = [False] * scene.n_robots
        self.outbox: list[tuple[int, int, str, Job | None, int]] = []

    def position(self, robot: int) -> tuple[float, float]:
        return ORIGIN

    def send(
        self, sender: int, receiver: int, kind: str, job: Job | None = None, slot: int = 0
    ) -> None:
        self.outbox.append((sender, receiver, kind, job, slot))

    def grasp(self, robot: int, job: Job) -> None:
        """Grasping is a world fact derived from states (carry behaviour, arrived)."""

    def release(self, robot: int) -> None:
        """Letting go likewise."""

    def subarea_unfinished(self, robot: int) -> bool:
        return not self.swept[robot]

    def waiting_at_job(self, robot: int) -> bool:
        return self.waiting[robot]


class Codec:
    """Turns the engine's agents into a state key and back. Jobs and messages are rebuilt from
    small tuples; message ids are fresh on every restore (the engine uses them only within
    one dispatch)."""

    def __init__(
        self,
        scene: Scene,
        protocol: ProtocolSet,
        peers_above: bool = False,
        unread_once_swept: frozenset[str] = frozenset(),
    ) -> None:
        self.scene = scene  # replaced by the explorer on every restore
        self.protocol = protocol
        # keep of ``blocked_peers`` only the robots of higher priority (``robot_key``)
        self.peers_above = peers_above
        # the states from which a robot that has finished its sweep never again fires a rule
        # whose decision reads ``blocked_peers`` (``Stepper``): there its peers are dropped
        self.unread_once_swept = unread_once_swept
        self._jobs: dict[JobKey, Job] = {}
        self._keep = {
            s: frozenset(e for e, where in protocol.keep.items() if s in where)
            for s in protocol.states
        }
        self._states = {s.name: s for s in protocol.states}
        self.next_id = 0

    def job(self, key: JobKey | None) -> Job | None:
        if key is None:
            return None
        found = self._jobs.get(key)
        if found is None or found.n_required != self.scene.needs[key[0]]:
            obj, owner = key
            found = self._jobs[key] = Job(obj, ORIGIN, self.scene.needs[obj], owner, 0)
        return found

    def found(self, obj: int, robot: int) -> Job:
        """The job of ``robot`` finding object ``obj``."""
        job = self.job((obj, robot))
        if job is None:  # unreachable: a key always gives a job
            raise RuntimeError(f"no job for object {obj}")
        return job

    def message(self, key: MsgKey) -> Message:
        kind, sender, receiver, job, slot = key
        self.next_id += 1
        return Message(self.next_id, kind, sender, receiver, 0, self.job(job), ORIGIN, slot)

    # robot key: (state, deferred, job, slot, partners, offered, blocked, replied, rank, swept,
    # arrived, left); jobs as (object, owner) pairs; ``left``: the object of its own find it
    # gave up while that object lay, or None (see ``step.left_after``)
    def robot_key(
        self,
        agent: Agent,
        rank: int,
        swept: bool,
        arrived: bool,
        left: int | None = None,
        *,
        ranks: tuple[int, ...] | list[int],
    ) -> RobotKey:
        """The agent's part of a state; ``ranks``: every robot's priority rank. With
        ``peers_above`` (every decision reads of ``blocked_peers`` only the robots of higher
        priority than the deciding one, and nothing else reads it) the key keeps only those:
        the others never change what the robot does, and ``_learn`` adds and forgets each
        peer on its own, so the key stays exact. A robot that has finished its sweep
        (``swept``) in a state of ``unread_once_swept`` keeps none: it will never read them."""
        m = agent.memory
        peers: Iterable[tuple[int, Job | None]] = m.blocked_peers.items()
        if self.forgets_peers(agent.state.name, swept):
            peers = ()
        elif self.peers_above:
            peers = [(r, j) for r, j in peers if ranks[r] < rank]
        return (
            agent.state.name,
            tuple(msg_key(d) for d in agent.deferred),
            job_key(m.job),
            m.slot,
            tuple(m.partners),
            job_key(m.offered),
            tuple(sorted((r, job_key(j)) for r, j in peers)),
            tuple(sorted(m.replied_while_blocked)),
            rank,
            swept,
            arrived,
            left,
        )

    def forgets_peers(self, state: str, swept: bool) -> bool:
        """Whether a robot in ``state`` keeps no blocked peer (see ``unread_once_swept``)."""
        return swept and state in self.unread_once_swept

    def restore(self, agent: Agent, key: RobotKey) -> None:
        state = self._states[str(key[0])]
        agent.state = state
        agent.row = self.protocol.table.get(state, {})
        agent.keep_here = self._keep[state]
        agent.entered_tick = 0
        agent.pending = None
        agent.deferred = [self.message(k) for k in key[1]]
        m = agent.memory
        m.job = self.job(key[2])
        m.slot = key[3]
        m.partners = list(key[4])
        m.offered = self.job(key[5])
        m.blocked_peers = {r: self.job(j) for r, j in key[6]}
        m.replied_while_blocked = set(key[7])


def job_key(job: Job | None) -> JobKey | None:
    return None if job is None else (job.object_id, job.owner)


def msg_key(m: Message) -> MsgKey:
    return (m.kind, m.sender, m.receiver, job_key(m.job), m.slot)


def receivers(sender: int, receiver: int, n: int) -> list[int]:
    if receiver == TO_ALL:
        return list(range(n))
    if receiver == TO_OTHERS:
        return [r for r in range(n) if r != sender]
    return [receiver]


# -- renaming robots (symmetry) -------------------------------------------------------------
def _p(p: tuple[int, ...], r: int) -> int:
    return p[r] if r >= 0 else r


def _pj(p: tuple[int, ...], j: JobKey | None) -> JobKey | None:
    return None if j is None else (j[0], p[j[1]])


def _pm(p: tuple[int, ...], m: MsgKey) -> MsgKey:
    return (m[0], p[m[1]], p[m[2]], _pj(p, m[3]), m[4])


def _pr(p: tuple[int, ...], k: RobotKey) -> RobotKey:
    return (
        k[0],
        tuple(_pm(p, m) for m in k[1]),
        _pj(p, k[2]),
        k[3],
        tuple(p[x] for x in k[4]),
        _pj(p, k[5]),
        tuple(sorted((p[x], _pj(p, j)) for x, j in k[6])),
        tuple(sorted(p[x] for x in k[7])),
        k[8],
        k[9],
        k[10],
        k[11],
    )


def permute(key: tuple[Any, ...], p: tuple[int, ...]) -> tuple[Any, ...]:
    """``key`` (five parts, or six with the untimed model's barriers) with robot r renamed
    p[r] everywhere."""
    homes, needs, robots, delivered, channels = key[:5]
    new: list[RobotKey] = [()] * len(p)
    for r, rk in enumerate(robots):
        new[p[r]] = _pr(p, rk)
    chans = tuple(sorted((p[s], p[r], tuple(_pm(p, m) for m in q)) for s, r, q in channels))
    out = (tuple(p[h] for h in homes), needs, tuple(new), delivered, chans)
    if len(key) == 5:
        return out
    timers: list[tuple[tuple[int, int, int], ...]] = [()] * len(p)
    for r, b in enumerate(key[5]):  # each robot's barrier (the untimed model's sixth part)
        timers[p[r]] = tuple(sorted((p[s], p[q], n) for s, q, n in b))
    return (*out, tuple(timers))


# -- renaming objects (symmetry) ------------------------------------------------------------
# Objects of one scene that lie in the same subarea and need the same n are interchangeable:
# nothing the engine or the world does depends on an object's number beyond telling objects
# apart (decisions rank by distance and sender, group by object, guards compare objects).
# A key names objects in fixed places, in an order that no object number changes (robots in
# order, their fields in order, blocked peers sorted by robot, channels by pair): renaming
# objects leaves that skeleton alone and maps the names in it, so a key is its skeleton plus
# the names in order (``object_names``) and whether each object is delivered.
def _jobs_of(rk: RobotKey) -> Iterable[JobKey | None]:
    for m in rk[1]:
        yield m[3]
    yield rk[2]
    yield rk[5]
    for _, j in rk[6]:
        yield j


def object_names(key: tuple[Any, ...]) -> list[int]:
    """The objects ``key`` names, in the order of the places that name them (with repeats)."""
    out: list[int] = []
    for rk in key[2]:
        out += [j[0] for j in _jobs_of(rk) if j is not None]
        if rk[11] is not None:
            out.append(rk[11])
    for _, _, q in key[4]:
        out += [m[3][0] for m in q if m[3] is not None]
    return out


def _sj(s: tuple[int, ...], j: JobKey | None) -> JobKey | None:
    return None if j is None else (s[j[0]], j[1])


def _sm(s: tuple[int, ...], m: MsgKey) -> MsgKey:
    return m if m[3] is None else (m[0], m[1], m[2], (s[m[3][0]], m[3][1]), m[4])


def rename_robot_objects(s: tuple[int, ...], rk: RobotKey) -> RobotKey:
    """Robot key ``rk`` with object o renamed s[o]."""
    return (
        rk[0],
        tuple(_sm(s, m) for m in rk[1]),
        _sj(s, rk[2]),
        *rk[3:5],
        _sj(s, rk[5]),
        tuple((r, _sj(s, j)) for r, j in rk[6]),  # sorted by robot, which renaming keeps
        *rk[7:11],
        None if rk[11] is None else s[rk[11]],
    )


def rename_objects(key: tuple[Any, ...], s: tuple[int, ...]) -> tuple[Any, ...]:
    """``key`` with object o renamed s[o] everywhere, where s maps objects to objects of the
    same subarea and n (so the homes and needs stay as they are); the parts past the fifth
    (timers, clocks) name no object."""
    homes, needs, robots, delivered, channels = key[:5]
    moved = [False] * len(delivered)
    for o, d in enumerate(delivered):
        moved[s[o]] = d
    chans = tuple((a, b, tuple(_sm(s, m) for m in q)) for a, b, q in channels)
    robots = tuple(rename_robot_objects(s, rk) for rk in robots)
    return (homes, needs, robots, tuple(moved), chans, *key[5:])


def least_renaming(
    key: tuple[Any, ...], groups: tuple[tuple[int, ...], ...]
) -> tuple[int, ...] | None:
    """The renaming s (within each group of interchangeable objects) that gives the least
    ``(object_names, delivered)`` of all renamings of ``key``, or None where that is no
    renaming at all. Each group's objects take its numbers in the order the key first names
    them, and those it never names take the rest, the ones not delivered first: two keys that
    are renamings of each other get the same renamed key (unnamed objects of one group with
    the same delivered flag are alike in every place)."""
    n = len(key[0])
    s = [-1] * n
    free: dict[int, list[int]] = {}
    group_of = [-1] * n
    for g, members in enumerate(groups):
        free[g] = list(members)  # ascending
        for o in members:
            group_of[o] = g
    for o in object_names(key):
        if s[o] < 0 and group_of[o] >= 0:
            s[o] = free[group_of[o]].pop(0)
    delivered = key[3]
    for o in sorted(
        (o for o in range(n) if s[o] < 0 and group_of[o] >= 0), key=delivered.__getitem__
    ):
        s[o] = free[group_of[o]].pop(0)
    out = tuple(o if x < 0 else x for o, x in enumerate(s))
    return None if out == tuple(range(n)) else out
