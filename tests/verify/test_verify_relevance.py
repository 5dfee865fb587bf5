"""Issue 12: ``verify`` stores of each robot's blocked peers (the robots it heard say they are
blocked) only those of higher priority than itself, since M-resolution, the one decision that
reads them, declares that it reads no other (``reads_blocked_peers = "above"``), and none at
all of a robot that has finished its sweep in a state from which no rule with that decision
can be reached without sensing an object. The oracle is
the exploration that keeps every peer (``relevance=False``): with the dropped peers cut out of
its states by the brute-force projection written here, it must give exactly the reduced
graph, state for state and edge for edge (the reduction is exact, a bisimulation), and the
same verdicts."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

from protocols import load
from protocols.strategies import Resolution
from protocols.verify.explore import explore, scenes
from protocols.verify.model import System
from protocols.verify.properties import check
from protocols.verify.step import R_BLOCKED as BLOCKED
from protocols.verify.step import R_RANK as RANK
from protocols.verify.step import R_STATE as STATE
from protocols.verify.step import R_SWEPT as SWEPT
from protocols.verify.timed import TimedSystem

# hcp's M-resolution fires in BLOCKED only (H17), entered from WAITING (H13), which a robot
# enters from SEARCHING on sensing an object (H1): once its sweep is done it never senses one,
# so outside these two states it never reads its peers again
READ_AGAIN = {"WAITING", "BLOCKED"}


def _project(key):
    """``key`` with each robot's blocked peers of lower priority (a larger rank) dropped, and
    every peer of a robot that has finished its sweep outside ``READ_AGAIN``."""
    robots = key[2]
    ranks = [rk[RANK] for rk in robots]

    def kept(rk):
        if rk[SWEPT] and rk[STATE] not in READ_AGAIN:
            return ()
        return tuple(p for p in rk[BLOCKED] if ranks[p[0]] < rk[RANK])

    cut = tuple((*rk[:BLOCKED], kept(rk), *rk[BLOCKED + 1 :]) for rk in robots)
    return (*key[:2], cut, *key[3:])


def _holds_a_lower_peer(key):
    """Whether some robot in ``key`` holds a blocked peer of lower priority than itself."""
    robots = key[2]
    return any(robots[p[0]][RANK] > rk[RANK] for rk in robots for p in rk[BLOCKED])


def _system(script, robots, timing, relevance, symmetry="rank"):
    # objects named as they are: the projection of a state may be a renaming of another's
    # (test_verify_objects tests the renaming of objects on its own)
    if timing is None:
        return System(load(script), robots, symmetry=symmetry, relevance=relevance, objects=False)
    return TimedSystem(load(script), robots, relevance=relevance, objects=False, **timing)


CASES = [
    ("hcp", 2, 1, 2, None),
    ("hcp", 2, 2, 2, {}),
    ("hcp", 2, 1, 2, {"any_timing": True}),
    ("hcp-literal", 2, 2, 2, {}),
    pytest.param("hcp", 2, 2, 2, None, marks=pytest.mark.slow),
    pytest.param("hcp", 3, 1, 2, {"any_timing": True}, marks=pytest.mark.slow),
]


@pytest.mark.parametrize("script", ["hcp", "hcp-literal"])
def test_the_states_where_a_swept_robot_never_reads_its_peers_again(script):
    system = System(load(script), 2)
    names = {s.name for s in system.protocol.states}
    assert system.codec.unread_once_swept == names - READ_AGAIN
    assert System(load(script), 2, relevance=False).codec.unread_once_swept == frozenset()


def test_without_blocked_messages_there_is_nothing_to_cut():
    """The script without deadlock handling never says it is blocked: the same graph."""
    full = explore(_system("hcp-no-deadlock-handling", 2, None, False), scenes(2, 2, 2))
    reduced = explore(_system("hcp-no-deadlock-handling", 2, None, True), scenes(2, 2, 2))
    assert list(full.keys) == list(reduced.keys)


@pytest.mark.parametrize(("script", "robots", "objects", "n_max", "timing"), CASES)
def test_the_reduced_graph_is_the_full_graph_with_the_unread_peers_cut_out(
    script, robots, objects, n_max, timing
):
    full_system = _system(script, robots, timing, relevance=False)
    reduced_system = _system(script, robots, timing, relevance=True)
    assert not full_system.stepper.peers_above and reduced_system.stepper.peers_above
    full = explore(full_system, scenes(robots, objects, n_max))
    reduced = explore(reduced_system, scenes(robots, objects, n_max))
    assert not full.truncated and not reduced.truncated
    # the full exploration does hold peers of lower priority, so there is something to cut
    assert any(_holds_a_lower_peer(full.keys[i]) for i in range(0, len(full.keys), 7))
    projected = [_project(full.keys[i]) for i in range(len(full.keys))]
    assert set(projected) == set(reduced.keys)
    assert len(reduced.keys) < len(full.keys)
    index = {k: i for i, k in enumerate(reduced.keys)}
    full_edges = {
        (index[projected[i]], cls, index[projected[j]])
        for i in range(len(full.keys))
        for cls, j in full.edges[i]
    }
    reduced_edges = {(i, cls, j) for i in range(len(reduced.keys)) for cls, j in reduced.edges[i]}
    assert full_edges == reduced_edges
    assert [f.prop for f in check(full, full_system.behaviour)] == [
        f.prop for f in check(reduced, reduced_system.behaviour)
    ]


def test_the_reduction_commutes_with_renaming_robots():
    """Without the renaming (every priority order its own initial state) peers are cut by
    their ranks, not their numbers: the same exactness holds."""
    full_system = _system("hcp", 2, None, relevance=False, symmetry="none")
    reduced_system = _system("hcp", 2, None, relevance=True, symmetry="none")
    full = explore(full_system, scenes(2, 1, 2))
    reduced = explore(reduced_system, scenes(2, 1, 2))
    assert {_project(full.keys[i]) for i in range(len(full.keys))} == set(reduced.keys)


def test_a_decision_that_may_read_every_peer_keeps_them_all(monkeypatch):
    """M-resolution without the declaration counts as reading every peer."""
    monkeypatch.delattr(Resolution, "reads_blocked_peers")
    system = System(load("hcp"), 2)
    assert not system.stepper.peers_above
    graph = explore(system, scenes(2, 1, 2))
    assert any(_holds_a_lower_peer(graph.keys[i]) for i in range(len(graph.keys)))


def _uses_of_blocked_peers(path, root):
    """Each ``.blocked_peers`` in the file, as (where, the names of the enclosing classes and
    functions, whether the outermost class declares it reads some of it)."""
    tree = ast.parse(path.read_text(), str(path))
    declared = {
        c.name
        for c in ast.walk(tree)
        if isinstance(c, ast.ClassDef)
        for s in c.body
        if isinstance(s, ast.Assign)
        and any(isinstance(t, ast.Name) and t.id == "reads_blocked_peers" for t in s.targets)
        and isinstance(s.value, ast.Constant)
        and s.value.value != "none"
    }
    out = []

    def walk(node, within):
        for child in ast.iter_child_nodes(node):
            here = within
            if isinstance(child, ast.FunctionDef | ast.ClassDef):
                here = (*within, child.name)
            if isinstance(child, ast.Attribute) and child.attr == "blocked_peers":
                where = f"{path.relative_to(root)}:{child.lineno}"
                out.append((where, here, bool(here) and here[0] in declared))
            walk(child, here)

    walk(tree, ())
    return out


def test_only_decisions_that_declare_it_read_blocked_peers():
    """The reductions are exact only while nothing but a decision that declares it reads
    ``blocked_peers``, and only ``_learn`` writes it: every use of the attribute in the
    engine's and the env's code is one of those (the verifier's own codec, which stores and
    restores it, aside)."""
    root = Path(__file__).resolve().parents[2]
    uses = [
        u
        for path in sorted([*root.glob("protocols/*.py"), *root.glob("ost_env/**/*.py")])
        for u in _uses_of_blocked_peers(path, root)
    ]
    other = [
        f"{w} in {'.'.join(names)}" for w, names, ok in uses if not ok and names[-1:] != ("_learn",)
    ]
    assert other == []
    # the scan sees the uses there are: M-resolution's read and _learn's two writes
    assert [names for _, names, ok in uses if ok] == [("Resolution", "options")]
    assert [names for _, names, _ in uses if names[-1:] == ("_learn",)] == [("_learn",)] * 2
