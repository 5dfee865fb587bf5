"""Breadth-first exploration of every reachable state of the abstract system, up to symmetry.

The initial states are every scene (each of M objects in one of N subareas, needing 1..K robots)
with every priority order of the robots (a rank per robot: the verdict holds for any fixed total
order, the env's ``index``, ``object-size`` and ``discovery-time`` rules among them); with a
symmetry reduction the identity order stands for all of them (see below). States are stored by
their canonical key (``System.canonical``); each keeps the edge it was first reached by, so the
shortest path to any state is known. States are numbered in the order they are found, so each
breadth-first level is a run of numbers (``Graph.levels``); a scene stopped at the state limit
has its first levels whole (``Graph.complete_depth``): every state within that many steps of the
initial state has all its successors, so a deadlock or a bad step there is real.
"""

from __future__ import annotations

import itertools
import time
from array import array
from collections.abc import Callable, Sequence
from typing import Any, TypeVar, overload

from protocols.verify.model import Key, System
from protocols.verify.world import Scene

T = TypeVar("T")


class Interned:
    """Each distinct value once, numbered in order of arrival."""

    __slots__ = ("ids", "values")

    def __init__(self) -> None:
        self.ids: dict[Any, int] = {}
        self.values: list[Any] = []

    def id(self, value: Any) -> int:
        found = self.ids.get(value)
        if found is None:
            found = self.ids[value] = len(self.values)
            self.values.append(value)
        return found


class _View(Sequence[T]):
    """A read-only sequence over the graph's states: item i is ``_item(i)``."""

    def __init__(self, graph: Graph, item: Callable[[int], T]) -> None:
        self._g = graph
        self._item = item

    def __len__(self) -> int:
        return self._g.size

    @overload
    def __getitem__(self, i: int) -> T: ...
    @overload
    def __getitem__(self, i: slice) -> list[T]: ...
    def __getitem__(self, i: int | slice) -> T | list[T]:
        n = self._g.size
        if isinstance(i, slice):
            return [self._item(k) for k in range(*i.indices(n))]
        if not -n <= i < n:
            raise IndexError(f"state {i} of {n}")
        return self._item(i % n)


MAX_STATES = 2**31 - 1
"""The most states a graph holds (their numbers are signed 32-bit)."""

Edge = tuple[tuple[object, ...], int]  # (fairness class, next state)


class _StateIndex:
    """The states by their rows of part numbers: an open-addressing hash table (linear
    probing, at most half full) whose slots hold state numbers + 1 (0: empty), 8 to 16 bytes a
    state; the rows themselves stay in the graph's ``rows`` (``width`` numbers a state). A dict
    from each row's bytes to its number takes about 150 bytes a state: most of a graph."""

    __slots__ = ("count", "mask", "rows", "slots", "width")

    def __init__(self, rows: array[int]) -> None:
        self.rows = rows
        self.width = 0
        self.count = 0
        self.mask = 15
        self.slots = array("I", bytes(4 * 16))

    def _slot(self, ids: array[int]) -> tuple[int, int]:
        """(state, slot): the state whose row is ``ids`` (-1 if none) and the slot that holds
        it or would."""
        rows, w, slots, mask = self.rows, self.width, self.slots, self.mask
        h = hash(ids.tobytes()) & mask
        while True:
            s = slots[h]
            if s == 0:
                return -1, h
            s -= 1
            if rows[w * s : w * s + w] == ids:
                return s, h
            h = (h + 1) & mask

    def find(self, ids: array[int]) -> int:
        """The state whose row is ``ids``, or -1."""
        return self._slot(ids)[0] if self.width == len(ids) else -1

    def add(self, ids: array[int]) -> tuple[int, bool]:
        """(state, new): the state whose row is ``ids``, or, if none, the next number (whose
        row the caller then appends to ``rows``)."""
        self.width = len(ids)
        if 2 * (self.count + 1) > self.mask:
            self._grow()
        found, h = self._slot(ids)
        if found >= 0:
            return found, False
        self.slots[h] = self.count + 1
        self.count += 1
        return self.count - 1, True

    def _grow(self) -> None:
        """Twice the slots, every state placed again."""
        self.mask = 2 * self.mask + 1
        self.place_all()

    def place_all(self) -> None:
        """Every state placed in fresh slots (``mask`` + 1 of them)."""
        slots = self.slots = array("I", bytes(4 * (self.mask + 1)))
        rows, w, mask = self.rows, self.width, self.mask
        for s in range(self.count):
            h = hash(rows[w * s : w * s + w].tobytes()) & mask
            while slots[h]:
                h = (h + 1) & mask
            slots[h] = s + 1


class Graph:
    """The explored state graph: state i is ``keys[i]`` (canonical); ``edges[i]`` lists
    ``(class, j)`` for each transition out of it (``targets(i)``: the j alone);
    ``parent[i]`` is ``(i', transition index)`` on a shortest path from an initial state
    (None for an initial state).

    Stored compactly (about 75 bytes a state untimed, most of it edges): each part of a key is
    numbered once (robot keys, channels and timers repeat across many states), a state is its
    parts' numbers, found again through an index of 4-byte slots (``_StateIndex``), and the
    edges of the states, expanded in order, lie in flat arrays."""

    def __init__(self) -> None:
        self.initial: list[int] = []
        self.undeclared: list[tuple[int, int, tuple[str, ...]]] = []
        # (state, transition index, what): steps that break the timed property (``timed``)
        self.flagged: list[tuple[int, int, str]] = []
        # every rule firing the model makes, as (state, event, rule, next state): what a
        # recorded env episode is checked against (trace conformance)
        self.fired: set[tuple[str, str, str, str]] = set()
        self.seconds = 0.0
        self.truncated = False
        self.size = 0  # states
        self.expanded = 0  # states 0..expanded-1 have their edges
        self._parts: list[Interned] = []
        self._rows = array("I")  # per state, its parts' numbers
        self._index = _StateIndex(self._rows)  # the numbers -> state
        self._pstate = array("i")  # state numbers: below 2**31 (the index's slots hold 2**32)
        self._pstep = array("B")  # widened to 32 bits past 255 (``add``)
        self._start = array("q", [0])
        self._to = array("i")
        self._cls = array("B")  # a handful of classes: widened to 32 bits past 255
        self._classes = Interned()
        self._near: tuple[Key | None, array[int]] = (None, array("I"))
        self.keys: _View[Key] = _View(self, self.key)
        self.edges: _View[list[Edge]] = _View(self, self._edges)
        self.parent: _View[tuple[int, int] | None] = _View(self, self._parent)

    def reindex(self) -> None:
        """The state index made again from the rows (``size`` states of ``len(parts)`` numbers
        each), as after a checkpoint is loaded: slots hold hashes of one process."""
        index = self._index = _StateIndex(self._rows)
        index.width, index.count = len(self._parts), self.size
        while 2 * (index.count + 1) > index.mask:
            index.mask = 2 * index.mask + 1
        index.place_all()

    def depth(self, i: int) -> int:
        """The length of the shortest path from an initial state to state i."""
        d = 0
        while (p := self._pstate[i]) >= 0:
            i, d = p, d + 1
        return d

    @property
    def levels(self) -> list[int]:
        """The first state of each breadth-first level (depth 0, 1, ...)."""
        depths = array("i", bytes(4 * self.size))
        out = [0] if self.size else []
        for i in range(1, self.size):
            p = self._pstate[i]
            d = depths[i] = 0 if p < 0 else depths[p] + 1  # a parent is found before its child
            if d == len(out):
                out.append(i)
        return out

    @property
    def complete_depth(self) -> int:
        """The largest d such that every state within d steps of an initial state has been
        expanded (-1 if none); the greatest depth once every state is expanded. States are
        numbered breadth-first, so depth never falls with the number: the levels before the
        first unexpanded state's are whole."""
        if self.size == 0:
            return -1
        if self.expanded < self.size:
            return self.depth(self.expanded) - 1
        return self.depth(self.size - 1)

    def _code(self, key: Key) -> array[int]:
        """The numbers of ``key``'s parts (numbering new parts)."""
        parts = self._parts
        if not parts:
            parts.extend(Interned() for _ in key)
        elif len(key) != len(parts):
            raise ValueError(f"a key of {len(key)} parts in a graph of {len(parts)}-part keys")
        # a successor shares most parts (the same objects) with the state it comes from
        near, near_ids = self._near
        ids = array("I", near_ids) if near is not None else array("I", bytes(4 * len(parts)))
        for k, v in enumerate(key):
            if near is None or v is not near[k]:
                part = parts[k]
                x = part.ids.get(v)
                if x is None:
                    x = part.ids[v] = len(part.values)
                    part.values.append(v)
                ids[k] = x
        return ids

    def find(self, key: Key) -> int | None:
        """The state whose key is ``key``, or None."""
        if not self._parts or len(key) != len(self._parts):
            return None
        ids = array("I")
        for part, v in zip(self._parts, key, strict=True):
            x = part.ids.get(v)
            if x is None:
                return None
            ids.append(x)
        found = self._index.find(ids)
        return None if found < 0 else found

    def key(self, i: int) -> Key:
        w = len(self._parts)
        row = self._rows[w * i : w * (i + 1)]
        return tuple(part.values[x] for part, x in zip(self._parts, row, strict=True))

    def part(self, i: int, k: int) -> Any:
        """Part k of state i's key (``key(i)[k]`` without building the rest)."""
        part = self._parts[k]
        return part.values[self._rows[len(self._parts) * i + k]]

    def part_id(self, i: int, k: int) -> int:
        """The number of part k of state i's key: equal numbers, equal parts."""
        return self._rows[len(self._parts) * i + k]

    def adjacency(self) -> tuple[array[int], array[int]]:
        """The edges as flat arrays ``(start, to)``: state i's lead to
        ``to[start[i]:start[i + 1]]`` (i < ``expanded``)."""
        return self._start, self._to

    def near(self, i: int) -> Key:
        """State i's key, remembered so that keys sharing its parts are stored faster."""
        key = self.key(i)
        w = len(self._parts)
        self._near = (key, self._rows[w * i : w * (i + 1)])
        return key

    def add(self, key: Key, parent: tuple[int, int] | None) -> tuple[int, bool]:
        ids = self._code(key)
        if self.size >= MAX_STATES:  # refused before anything is stored
            found = self._index.find(ids)
            if found >= 0:
                return found, False
            raise OverflowError(
                f"a graph holds at most {MAX_STATES:,} states (numbered in 32 bits); explore "
                "with a lower state limit (--max-states)"
            )
        i, new = self._index.add(ids)
        if not new:
            return i, False
        self._rows.extend(ids)
        self._pstate.append(-1 if parent is None else parent[0])
        step = 0 if parent is None else parent[1]
        if step > 255 and self._pstep.typecode == "B":
            self._pstep = array("i", self._pstep)  # a state of more than 256 transitions
        self._pstep.append(step)
        self.size += 1
        return i, True

    def expand(self, i: int, edges: list[Edge]) -> None:
        """Record the edges out of state i; states are expanded in order, each once."""
        if i != self.expanded:
            raise ValueError(f"state {i} expanded out of order (next: {self.expanded})")
        for c, j in edges:
            x = self._classes.id(c)
            if x > 255 and self._cls.typecode == "B":
                self._cls = array("i", self._cls)  # more than 256 classes
            self._cls.append(x)
            self._to.append(j)
        self._start.append(len(self._to))
        self.expanded += 1

    def _edges(self, i: int) -> list[Edge]:
        if i >= self.expanded:
            return []
        a, b = self._start[i], self._start[i + 1]
        classes = self._classes.values
        return [(classes[c], j) for c, j in zip(self._cls[a:b], self._to[a:b], strict=True)]

    def _parent(self, i: int) -> tuple[int, int] | None:
        p = self._pstate[i]
        return None if p < 0 else (p, self._pstep[i])

    def targets(self, i: int) -> array[int]:
        """The states the transitions out of state i lead to."""
        if i >= self.expanded:
            return array("i")
        return self._to[self._start[i] : self._start[i + 1]]


def scenes(n_robots: int, n_objects: int, n_max: int) -> list[Scene]:
    """Every scene up to renaming the objects: objects listed by (subarea, n), sorted."""
    out = []
    kinds = list(itertools.product(range(n_robots), range(1, n_max + 1)))
    for combo in itertools.combinations_with_replacement(kinds, n_objects):
        homes = tuple(h for h, _ in combo)
        needs = tuple(n for _, n in combo)
        out.append(Scene(n_robots, homes, needs))
    return out


def explore(
    system: System,
    scene_list: list[Scene],
    limit: int = 2_000_000,
    report: Callable[[Graph, float], None] | None = None,
    every: float = 60.0,
    resume: Graph | None = None,
) -> Graph:
    """Every state reachable from the scenes' initial states (stopping at ``limit`` states).
    ``report``, if given, is called with the graph so far and the seconds since the start
    about every ``every`` seconds while it grows (looked at every 16,384 states expanded).
    ``resume``: a graph of these scenes explored part way (a checkpoint's, whose ``seconds``
    are the time spent on it so far), explored on from where it stopped."""
    start = time.perf_counter()
    if resume is not None:
        return _explore(system, resume, limit, report, every, start - resume.seconds)
    g = Graph()
    # with a symmetry reduction, the identity order suffices: scene S under priority order p
    # is scene p(S) under the identity, and the scene list holds p(S) for every p (it lists
    # every multiset of (subarea, n)); without one, every order is explored
    orders = (
        list(itertools.permutations(range(system.n)))
        if system.symmetry == "none"
        else [tuple(range(system.n))]
    )
    for scene in scene_list:
        for ranks in orders:
            key = system.initial_canonical(scene, ranks)
            i, new = g.add(key, None)
            if new:
                g.initial.append(i)
    return _explore(system, g, limit, report, every, start)


def _explore(
    system: System,
    g: Graph,
    limit: int,
    report: Callable[[Graph, float], None] | None,
    every: float,
    start: float,
) -> Graph:
    """Expand the states of ``g`` from ``g.expanded`` on; ``start``: when the scene began, on
    the ``perf_counter`` clock."""
    last = time.perf_counter()
    as_is = system.steps_canonical
    # states are numbered as found and expanded in that order: the breadth-first queue is
    # the states from ``expanded`` to ``size``
    while g.expanded < g.size:
        i = g.expanded
        key = g.near(i)
        out: list[tuple[tuple[object, ...], int]] = []
        for t_index, t in enumerate(system.successors(key)):
            nxt = t.key if as_is else system.canonical(t.key)
            if t.flag:
                g.flagged.append((i, t_index, t.flag))
            if t.key == key:
                continue  # nothing changed: not a step (one that only renames is a step)
            j, _ = g.add(nxt, (i, t_index))
            out.append((t.cls, j))
            if t.undeclared:
                g.undeclared.append((i, t_index, t.undeclared))
            for f in t.firings:
                g.fired.add((f.state, f.event, f.rule, f.next_state))
        g.expand(i, out)
        if len(g.keys) > limit:
            g.truncated = True
            break
        # told between two states, within the limit: a graph saved here explores on as this one
        if report is not None and not g.expanded & 0x3FFF:
            now = time.perf_counter()
            if now - last >= every:
                last = now
                report(g, now - start)
    g.seconds = time.perf_counter() - start
    return g
