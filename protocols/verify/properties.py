"""The properties checked on an explored graph, each giving a witness state when it fails.

- **deadlock**: a state without successors other than "every object delivered" (of a scene
  stopped at the state limit, only the expanded states are known: those are checked);
- **completion**: from every state, some path reaches "every object delivered";
- **progress**: no cycle that a fair run can follow forever before completion. Fairness
  (strong): a transition class (``deliver s r``, ``cond r``, ``arrive r``, ``sweep r``,
  ``transport o``) enabled again and again is taken again and again: messages arrive, journeys
  end, sweeps go on, and a robot whose timeout keeps falling due times out. Delivered objects
  never come back, so every cycle before completion is progress-free;
- **safety** (every state): no more robots committed to an object than it needs; no owner with
  more partners than n_i - 1; no robot a partner of two groups at once (a group lives while its
  owner's object is not delivered: once it is, the owner's list of partners is history, kept
  until the owner handles C-delivered, while its partners may already have joined others);
- **early-blocked** (timed variant only, see ``timed``): no ``blocked`` broadcast while some
  robot is neither WAITING nor BLOCKED;
- **unanswered**: no reply left unanswered forever: in no state from which the run cannot move
  on (a deadlock, or a bottom component of the graph) does a robot that replied still stand
  awaiting the answer with no message in flight to it.
"""

from __future__ import annotations

from array import array
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass

from protocols.model import COMMITTED_BEHAVIOURS
from protocols.verify.explore import Graph
from protocols.verify.model import R_JOB, R_OFFERED, R_PARTNERS, R_STATE, Key


@dataclass(frozen=True)
class Finding:
    prop: str  # one of run.PROPERTIES
    message: str
    state: int  # the witness state (or the entry of the cycle)
    cycle: tuple[int, ...] = ()  # for progress: states of a cycle from ``state`` back to it
    cycle_classes: tuple[tuple[object, ...], ...] = ()  # the class of each of its edges
    step: int = -1  # for a step that breaks a property: its transition index from ``state``


def done(key: Key) -> bool:
    return all(key[3])


def check(g: Graph, behaviour: dict[str, str]) -> list[Finding]:
    out: list[Finding] = []
    out += _safety(g, behaviour)
    finished = _finished(g)
    start, _ = g.adjacency()
    for i in range(g.expanded):  # an unexpanded state (a stopped scene's) has unknown successors
        if start[i] == start[i + 1] and not finished[i]:
            out.append(Finding("deadlock", "no transition, and not every object delivered", i))
            break
    fair, unanswered, reach = _components(g, finished, behaviour)
    stuck = reach.count(0)
    if stuck:
        out.append(
            Finding(
                "completion",
                f"{stuck} states from which completion is unreachable",
                reach.index(0),
            )
        )
    out += fair
    out += unanswered
    for i, t_index, kinds in g.undeclared[:1]:
        out.append(Finding("declared-sends", f"transition {t_index} sends undeclared {kinds}", i))
    for i, t_index, what in g.flagged[:1]:  # breadth-first: the first is the nearest
        out.append(Finding("early-blocked", what, i, step=t_index))
    return out


def _finished(g: Graph) -> bytearray:
    """Per state, 1 if every object is delivered (``done``), else 0."""
    return bytearray(all(g.part(i, 3)) for i in range(len(g.keys)))


class Marks:
    """Tarjan's marks per state of a graph (4 + 4 + 1 bytes a state, not a dict entry and an
    int each), made once and reused by every :func:`sccs` call given them: each call clears
    the marks of its own nodes when it ends, so a call on a small part costs its part only."""

    def __init__(self, n: int) -> None:
        self.index = array("i", [-1]) * n  # a graph's states are numbered below 2**31
        self.low = array("i", [0]) * n
        self.on = bytearray(n)


def sccs(
    g: Graph,
    nodes: Sequence[int],
    inside: bytearray | None = None,
    marks: Marks | None = None,
) -> Iterator[list[int]]:
    """Tarjan's strongly connected components of the subgraph on ``nodes`` (ascending; iterative),
    each yielded as it is found (a graph of millions of states has about as many components:
    kept all at once, they would take more memory than the graph). ``inside``: per state of
    the graph, 1 if it is one of ``nodes`` (a byte a state, where a set of them would take
    about 70); None: ``nodes`` is every state."""
    m = Marks(len(g.keys)) if marks is None else marks
    index, low, on = m.index, m.low, m.on
    if marks is None:
        yield from _tarjan(g, nodes, inside, index, low, on)
        return
    try:
        yield from _tarjan(g, nodes, inside, index, low, on)
    finally:  # also when the caller stops early: the marks are clean for the next call
        for v in nodes:
            index[v] = -1
            on[v] = 0


def _tarjan(
    g: Graph,
    nodes: Sequence[int],
    inside: bytearray | None,
    index: array[int],
    low: array[int],
    on: bytearray,
) -> Iterator[list[int]]:
    stack: list[int] = []
    counter = 0
    for root in nodes:
        if index[root] >= 0:
            continue
        work = [(root, 0)]
        while work:
            v, pos = work.pop()
            if pos == 0:
                index[v] = low[v] = counter
                counter += 1
                stack.append(v)
                on[v] = 1
            succ = g.targets(v) if inside is None else [j for j in g.targets(v) if inside[j]]
            for k in range(pos, len(succ)):
                w = succ[k]
                if index[w] < 0:
                    work.append((v, k + 1))
                    work.append((w, 0))
                    break
                if on[w]:
                    low[v] = min(low[v], index[w])
            else:
                if low[v] == index[v]:
                    comp = []
                    while True:
                        w = stack.pop()
                        on[w] = 0
                        comp.append(w)
                        if w == v:
                            break
                    yield comp
                if work:
                    parent = work[-1][0]
                    low[parent] = min(low[parent], low[v])


def _components(
    g: Graph, finished: bytearray, behaviour: dict[str, str]
) -> tuple[list[Finding], list[Finding], bytearray]:
    """The progress and unanswered findings and, per state, 1 if some path from it reaches a
    finished state (else 0), from one pass of Tarjan's algorithm over every state. Delivered
    objects stay delivered, so no finished state reaches an unfinished one: the components of
    the whole graph are those of its unfinished part (where progress looks for a fair one, in
    the same order) and those of its finished part. Tarjan's algorithm yields a component only
    after every component it reaches, so whether one reaches a finished state is known from
    its own states and the components its edges lead out to (no reversed edges kept)."""
    n = len(g.keys)
    member = bytearray(n)  # the component being looked at
    reach = bytearray(n)
    fair: list[int] | None = None
    rests: list[array[int]] = []
    unanswered: Finding | None = None
    for comp in sccs(g, range(n)):
        for i in comp:
            member[i] = 1
        bottom = True
        reaches = finished[comp[0]]
        for i in comp:
            for j in g.targets(i):
                if not member[j]:
                    bottom = False
                    reaches |= reach[j]
        if any(finished[i] != finished[comp[0]] for i in comp):
            raise ValueError(
                f"state {comp[0]} and a state of another delivery status reach each other: "
                "a delivered object became undelivered"
            )
        for i in comp:
            member[i] = 0
            reach[i] = reaches
        if fair is None and not finished[comp[0]]:
            fair, rest = _fairness(g, comp, member)
            if rest:
                rests.append(rest)
        if bottom:  # the run cannot move on from here
            found = _unanswered_in(g, comp, behaviour)
            if found is not None and (unanswered is None or found.state < unanswered.state):
                unanswered = found
    if fair is None:
        fair = _fair_component(g, rests)
    # states are numbered in breadth-first order: the least is the nearest witness
    return _fair_cycles(g, fair), [] if unanswered is None else [unanswered], reach


def _fairness(g: Graph, comp: list[int], member: bytearray) -> tuple[list[int] | None, array[int]]:
    """(``comp`` if a strongly fair run can stay in it forever, else None; the states of it
    where no class is enabled that is never taken inside it, ascending: what is left to search
    when it is not). ``member``: a per-state byte, 0 everywhere, used to mark ``comp``."""
    if len(comp) == 1 and comp[0] not in g.targets(comp[0]):
        return None, array("i")
    for i in comp:
        member[i] = 1
    enabled = {c for i in comp for c, _ in g.edges[i]}
    taken = {c for i in comp for c, j in g.edges[i] if member[j]}
    for i in comp:
        member[i] = 0
    bad = enabled - taken
    if not bad:
        return comp, array("i")
    return None, array("i", sorted(i for i in comp if not any(c in bad for c, _ in g.edges[i])))


def _fair_cycles(g: Graph, comp: list[int] | None) -> list[Finding]:
    if comp is None:
        return []
    members = set(comp)
    entry = min(comp, key=g.depth)
    states, classes = _cycle(g, entry, members)
    return [
        Finding(
            "progress",
            f"a fair cycle without progress: {len(comp)} states, none delivers",
            entry,
            states,
            cycle_classes=classes,
        )
    ]


def _fair_component(g: Graph, work: list[array[int]]) -> list[int] | None:
    """A strongly connected set of states a strongly fair run can stay in forever, or None
    (``work``: the parts to search, each ascending, the last first).

    A component fails fairness if some class enabled in one of its states is never taken on
    an edge inside it; the states where such a class is enabled are then left out and what is
    left is searched again (Emerson-Lei). Parts and components are marked in per-state bytes."""
    if not work:
        return None
    marks = Marks(len(g.keys))
    inside = bytearray(len(g.keys))  # the part being searched
    member = bytearray(len(g.keys))  # the component being looked at
    while work:
        part = work.pop()
        for v in part:
            inside[v] = 1
        found = None
        rests: list[array[int]] = []
        for comp in sccs(g, part, inside, marks):
            found, rest = _fairness(g, comp, member)
            if found is not None:
                break
            if rest:
                rests.append(rest)
        for v in part:
            inside[v] = 0
        if found is not None:
            return found
        work += rests
    return None


def _cycle(
    g: Graph, entry: int, members: set[int]
) -> tuple[tuple[int, ...], tuple[tuple[object, ...], ...]]:
    """A cycle from ``entry`` back to it inside the component that a strongly fair run can
    follow forever: every class enabled in a state it visits is taken on one of its edges.
    The shortest cycle through ``entry``, and while some class enabled on it is not taken,
    a detour from ``entry`` to an edge of that class and back (the component, being fair,
    has one). Returns its states and the class of each edge (the table shows it once)."""
    hops = _shortest(g, entry, members, lambda _cls, j: j == entry)
    while True:
        states = [entry, *(j for _, j in hops)]
        taken = {cls for cls, _ in hops}
        missing = sorted({c for i in states for c, _ in g.edges[i]} - taken, key=repr)
        if not missing:
            return tuple(states), tuple(cls for cls, _ in hops)

        def wanted(cls: tuple[object, ...], _j: int, want: tuple[object, ...] = missing[0]) -> bool:
            return cls == want

        hops += _shortest(g, entry, members, wanted)
        hops += _shortest(g, hops[-1][1], members, lambda _cls, j: j == entry)


def _shortest(
    g: Graph,
    start: int,
    members: set[int],
    goal: Callable[[tuple[object, ...], int], bool],
) -> list[tuple[tuple[object, ...], int]]:
    """The fewest edges inside ``members`` from ``start`` up to and including a first edge
    ``(class, j)`` with ``goal(class, j)``, as ``[(class, j), ...]``."""
    prev: dict[int, tuple[int, tuple[object, ...]]] = {}
    frontier = [start]
    seen = {start}
    while frontier:
        nxt = []
        for v in frontier:
            for cls, w in g.edges[v]:
                if w not in members:
                    continue
                if goal(cls, w):
                    path = [(cls, w)]
                    x = v
                    while x != start:
                        px, pc = prev[x]
                        path.append((pc, x))
                        x = px
                    return list(reversed(path))
                if w not in seen:
                    seen.add(w)
                    prev[w] = (v, cls)
                    nxt.append(w)
        frontier = nxt
    raise ValueError("no such edge in the component")  # a component is strongly connected


def _safety(g: Graph, behaviour: dict[str, str]) -> list[Finding]:
    seen: set[tuple[int, int, int]] = set()  # safety reads needs, robots and delivered only
    for i in range(len(g.keys)):
        parts = (g.part_id(i, 1), g.part_id(i, 2), g.part_id(i, 3))
        if parts in seen:
            continue
        seen.add(parts)
        needs = g.part(i, 1)
        robots = g.part(i, 2)
        delivered = g.part(i, 3)
        committed: dict[int, int] = {}
        partner_of: dict[int, int] = {}
        for r, rk in enumerate(robots):
            job = rk[R_JOB]
            if job is not None and behaviour[rk[R_STATE]] in COMMITTED_BEHAVIOURS:
                committed[job[0]] = committed.get(job[0], 0) + 1
            if job is not None and job[1] == r and len(rk[R_PARTNERS]) > needs[job[0]] - 1:
                return [
                    Finding("safety", f"robot {r} accepted more partners than o{job[0]} needs", i)
                ]
            if job is None or job[1] != r or delivered[job[0]]:
                continue  # a group lives while its owner's object is not delivered
            for p in rk[R_PARTNERS]:
                if p in partner_of:
                    return [
                        Finding("safety", f"robot {p} is a partner of {partner_of[p]} and {r}", i)
                    ]
                partner_of[p] = r
        for obj, count in committed.items():
            if count > needs[obj]:
                return [
                    Finding(
                        "safety", f"{count} robots committed to o{obj}, which needs {needs[obj]}", i
                    )
                ]
    return []


def _unanswered_in(g: Graph, comp: list[int], behaviour: dict[str, str]) -> Finding | None:
    """In a bottom component (a deadlock, or states the run cannot leave): the least state where
    a robot that replied still stands awaiting the answer with no message in flight to it."""
    found = None
    for i in comp:
        if found is not None and i > found.state:
            continue
        key = g.keys[i]
        waiting = set()
        for r, rk in enumerate(key[2]):
            if behaviour[rk[R_STATE]] == "stand" and rk[R_OFFERED] is not None:
                waiting.add(r)
        inflight = {r for _, r, q in key[4] if q}
        left = sorted(waiting - inflight)
        if left:
            found = Finding(
                "unanswered",
                f"robot {left[0]} replied and waits for an answer that never comes",
                i,
            )
    return found
