"""Breadth-first exploration of every reachable state of the abstract system, up to symmetry.

The initial states are every scene (each of M objects in one of N subareas, needing 1..K robots)
with every priority order of the robots (a rank per robot: the verdict holds for any fixed total
order, the env's ``index``, ``object-size`` and ``discovery-time`` rules among them); with a
symmetry reduction the identity order stands for all of them (see below). States are stored by
their canonical key (``System.canonical``); each keeps the edge it was first reached by, so the
shortest path to any state is known.
"""

from __future__ import annotations

import itertools
import time
from collections import deque
from dataclasses import dataclass, field

from protocols.verify.model import Key, System
from protocols.verify.world import Scene


@dataclass
class Graph:
    """The explored state graph: state i is ``keys[i]`` (canonical); ``edges[i]`` lists
    ``(class, j)`` for each transition out of it; ``parent[i]`` is ``(i', transition index)``
    on a shortest path from an initial state (None for an initial state)."""

    keys: list[Key] = field(default_factory=list)
    index: dict[Key, int] = field(default_factory=dict)
    edges: list[list[tuple[tuple[object, ...], int]]] = field(default_factory=list)
    parent: list[tuple[int, int] | None] = field(default_factory=list)
    initial: list[int] = field(default_factory=list)
    undeclared: list[tuple[int, int, tuple[str, ...]]] = field(default_factory=list)
    # (state, transition index, what): steps that break the timed property (``timed``)
    flagged: list[tuple[int, int, str]] = field(default_factory=list)
    # every rule firing the model makes, as (state, event, rule, next state): what a recorded
    # env episode is checked against (trace conformance)
    fired: set[tuple[str, str, str, str]] = field(default_factory=set)
    seconds: float = 0.0
    truncated: bool = False

    def add(self, key: Key, parent: tuple[int, int] | None) -> tuple[int, bool]:
        found = self.index.get(key)
        if found is not None:
            return found, False
        i = len(self.keys)
        self.keys.append(key)
        self.index[key] = i
        self.edges.append([])
        self.parent.append(parent)
        return i, True


def scenes(n_robots: int, n_objects: int, n_max: int) -> list[Scene]:
    """Every scene up to renaming the objects: objects listed by (subarea, n), sorted."""
    out = []
    kinds = list(itertools.product(range(n_robots), range(1, n_max + 1)))
    for combo in itertools.combinations_with_replacement(kinds, n_objects):
        homes = tuple(h for h, _ in combo)
        needs = tuple(n for _, n in combo)
        out.append(Scene(n_robots, homes, needs))
    return out


def explore(system: System, scene_list: list[Scene], limit: int = 2_000_000) -> Graph:
    """Every state reachable from the scenes' initial states (stopping at ``limit`` states)."""
    start = time.perf_counter()
    g = Graph()
    queue: deque[int] = deque()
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
                queue.append(i)
    as_is = system.steps_canonical
    while queue:
        i = queue.popleft()
        key = g.keys[i]
        for t_index, t in enumerate(system.successors(key)):
            nxt = t.key if as_is else system.canonical(t.key)
            if t.flag:
                g.flagged.append((i, t_index, t.flag))
            if nxt == key:
                continue  # nothing changed: not a step
            j, new = g.add(nxt, (i, t_index))
            g.edges[i].append((t.cls, j))
            if t.undeclared:
                g.undeclared.append((i, t_index, t.undeclared))
            for f in t.firings:
                g.fired.add((f.state, f.event, f.rule, f.next_state))
            if new:
                queue.append(j)
        if len(g.keys) > limit:
            g.truncated = True
            break
    g.seconds = time.perf_counter() - start
    return g
