"""Issue 12: interchangeable objects (the same subarea and n) are stored once per renaming of
them. The oracle is the exploration that renames no object, with every state then renamed
by the brute-force renamer of ``test_verify_reductions`` over every renaming of the scene's
interchangeable objects: the same classes, one state per class, the same edges between
classes and the same verdicts; and each counterexample walked with the objects' own names
is a run of the model that renames nothing."""

from __future__ import annotations

import itertools

import pytest
from test_verify_reductions import _objects

from protocols import load
from protocols.verify.counterexample import trace
from protocols.verify.explore import explore
from protocols.verify.model import System
from protocols.verify.properties import check
from protocols.verify.timed import TimedSystem
from protocols.verify.world import Scene


def _system(script: str, n: int, mode: str, objects: bool) -> System:
    if mode == "untimed":
        return System(load(script), n, objects=objects)
    return TimedSystem(load(script), n, any_timing=mode == "any", objects=objects)


def _renamings(scene: Scene) -> list[tuple[int, ...]]:
    kinds = list(zip(scene.homes, scene.needs, strict=True))
    return [
        p
        for p in itertools.permutations(range(len(kinds)))
        if all(kinds[p[o]] == kinds[o] for o in range(len(kinds)))
    ]


def _orbit(key, renamings):
    return min(repr(_objects(key, s)) for s in renamings)


CASES = [
    ("hcp", 2, "untimed", Scene(2, (0, 0), (2, 2))),
    ("hcp", 2, "timed", Scene(2, (0, 0), (2, 2))),
    ("hcp", 2, "any", Scene(2, (0, 0), (2, 2))),
    ("hcp", 2, "any", Scene(2, (1, 1, 1), (1, 1, 1))),
    ("hcp-literal", 2, "untimed", Scene(2, (1, 1), (2, 2))),
    ("hcp-no-deadlock-handling", 2, "untimed", Scene(2, (0, 0, 1), (2, 2, 1))),
]


@pytest.mark.parametrize(("script", "n", "mode", "scene"), CASES)
def test_one_state_per_renaming_of_the_objects_with_the_same_edges_and_verdicts(
    script, n, mode, scene
):
    plain = _system(script, n, mode, objects=False)
    reduced = _system(script, n, mode, objects=True)
    full = explore(plain, [scene])
    small = explore(reduced, [scene])
    renamings = _renamings(scene)
    assert len(renamings) > 1
    classes = {_orbit(k, renamings) for k in full.keys}
    assert {_orbit(k, renamings) for k in small.keys} == classes
    assert len(small.keys) == len(classes) < len(full.keys)  # one state per class: it reduces
    # canonical: every renaming of a stored state is stored as that state
    for k in small.keys[:: max(1, len(small.keys) // 400)]:
        assert {reduced.canonical(_objects(k, s)) for s in renamings} == {k}

    # the same edges between classes, the steps that only rename objects among them
    def edges(g):
        out = set()
        for i in range(len(g.keys)):
            a = _orbit(g.keys[i], renamings)
            out |= {(a, c, _orbit(g.keys[j], renamings)) for c, j in g.edges[i]
                    if c[0] != "transport"}  # fmt: skip
        return out

    assert edges(small) == edges(full)
    assert [f.prop for f in check(small, reduced.behaviour)] == [
        f.prop for f in check(full, plain.behaviour)
    ]


def _replays(plain: System, scene: Scene, steps, cycle_from: int) -> None:
    """Each step is a step of ``plain`` (which renames no object) from where the one before
    left, and the cycle comes back to where it started."""
    here = plain.initial_canonical(scene, tuple(range(plain.n)))
    at_cycle = here if cycle_from == 0 else None
    for k, s in enumerate(steps):
        t = s.transition
        match = [u for u in plain.successors(here) if u.key == t.key and u.what == t.what]
        assert match, f"step {k + 1} ({t.label}) is no step of the model"
        here = t.key
        if k + 1 == cycle_from:
            at_cycle = here
    if cycle_from < len(steps):
        assert here == at_cycle


@pytest.mark.parametrize(
    ("script", "scene", "props"),
    [
        ("hcp-no-deadlock-handling", Scene(2, (0, 0), (2, 2)), ["deadlock", "completion"]),
        ("hcp-literal", Scene(2, (1, 1), (2, 2)), ["completion", "progress"]),
    ],
)
def test_counterexamples_keep_the_objects_names(script, scene, props):
    reduced = System(load(script), 2)
    plain = System(load(script), 2, objects=False)
    graph = explore(reduced, [scene])
    findings = check(graph, reduced.behaviour)
    assert [f.prop for f in findings] == props
    for f in findings:
        where, steps, cycle_from = trace(reduced, graph, f)
        assert where == scene
        _replays(plain, scene, steps, cycle_from)
        if f.prop == "progress":
            assert cycle_from < len(steps)
            # the cycle's steps take every class enabled on it, read off the model itself
            cycle = steps[cycle_from:]
            taken = {s.transition.cls for s in cycle}
            states = [steps[cycle_from - 1].transition.key] + [s.transition.key for s in cycle]
            enabled = {u.cls for k in states for u in plain.successors(k) if u.key != k}
            assert enabled <= taken
