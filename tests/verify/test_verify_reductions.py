"""Issue 12: what makes ``verify`` fast changes no verdict. Each reduction is compared with
the exploration without it (the oracle): the memo of engine steps with the engine run afresh
on every step, the renaming of robots and objects with no renaming at all (states compared
after a brute-force renaming written here), scene-by-scene checking with one whole graph."""

from __future__ import annotations

import itertools

import pytest

from protocols import load
from protocols.verify.explore import explore, scenes
from protocols.verify.model import System, permute
from protocols.verify.properties import check
from protocols.verify.run import verify

SIZES = [
    pytest.param("hcp", 2, 2, 2, marks=pytest.mark.slow),
    ("hcp-no-deadlock-handling", 2, 2, 2),
    pytest.param("hcp-literal", 2, 2, 2, marks=pytest.mark.slow),
]


def _view(t):
    return (t.cls, t.what, t.key, t.firings, t.sent, t.undeclared, t.fate)


@pytest.mark.parametrize(("approach_failures", "objects"), [(False, 2), (True, 1)])
def test_remembered_steps_are_the_engine_run_afresh(approach_failures, objects):
    script = load("hcp")
    memo = System(script, 2, approach_failures)
    fresh = System(script, 2, approach_failures, memo=False)
    graph = explore(memo, scenes(2, objects, 2))
    assert memo.stepper.misses < len(graph.keys)  # the memo is used
    for key in graph.keys[::11]:
        assert [_view(t) for t in memo.successors(key)] == [_view(t) for t in fresh.successors(key)]


def _objects(key, sigma):
    """``key`` with object o renamed sigma[o] everywhere (jobs are (object, owner))."""
    homes, needs, robots, delivered, channels = key[:5]  # the timers (key[5]) name no object

    def job(j):
        return None if j is None else (sigma[j[0]], j[1])

    def msg(m):
        return (m[0], m[1], m[2], job(m[3]), m[4])

    def robot(rk):
        blocked = tuple(sorted((r, job(j)) for r, j in rk[6]))
        left = None if rk[11] is None else sigma[rk[11]]  # the object it gave up
        return (rk[0], tuple(map(msg, rk[1])), job(rk[2]), rk[3], rk[4], job(rk[5]), blocked,
                *rk[7:11], left)  # fmt: skip

    def moved(seq):
        out = [None] * len(seq)
        for o, x in enumerate(seq):
            out[sigma[o]] = x
        return tuple(out)

    chans = tuple((s, r, tuple(map(msg, q))) for s, r, q in channels)
    return (moved(homes), moved(needs), tuple(map(robot, robots)), moved(delivered), chans,
            *key[5:])  # fmt: skip


def _orbit(key):
    """One representative of ``key`` under every renaming of robots and of objects: the
    least over all of them (``model.permute`` renames robots; it is checked in test_verify)."""
    robots = list(itertools.permutations(range(len(key[2]))))
    objects = list(itertools.permutations(range(len(key[0]))))
    return min(repr(_objects(permute(key, p), s)) for p in robots for s in objects)


@pytest.mark.parametrize(("script", "robots", "objects", "n_max"), SIZES)
def test_renaming_merges_exactly_the_renamed_states(script, robots, objects, n_max):
    plain = System(load(script), robots, symmetry="none")
    full = explore(plain, scenes(robots, objects, n_max))
    reduced_system = System(load(script), robots)
    reduced = explore(reduced_system, scenes(robots, objects, n_max))
    assert len(full.keys) > len(reduced.keys)  # it does reduce
    assert {_orbit(k) for k in full.keys} == {_orbit(k) for k in reduced.keys}
    assert [f.prop for f in check(full, plain.behaviour)] == [
        f.prop for f in check(reduced, reduced_system.behaviour)
    ]


@pytest.mark.parametrize(("script", "robots", "objects", "n_max"), SIZES)
def test_scene_by_scene_gives_the_whole_graphs_verdict(script, robots, objects, n_max):
    system = System(load(script), robots)
    whole = explore(system, scenes(robots, objects, n_max))
    verdict = verify(load(script), robots, objects, n_max)
    assert verdict.states == len(whole.keys)
    assert [f.prop for f in verdict.findings] == [f.prop for f in check(whole, system.behaviour)]
