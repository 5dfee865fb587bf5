"""The graph properties (deadlock, completion, progress, unanswered) on graphs written here,
each with the smallest graph that breaks it and the smallest change that mends it: the
explorer's graphs test them only through the known-bad scripts."""

from __future__ import annotations

from protocols import load
from protocols.verify.explore import Graph
from protocols.verify.model import System
from protocols.verify.properties import check

BEHAVIOUR = System(load("hcp"), 2).behaviour
REPLY = ("reply", 1, 0, (0, 0), 0)


def robot(state, offered=None, rank=0):
    # (state, deferred, job, slot, partners, offered, blocked, replied, rank, swept, arrived,
    # left)
    return (state, (), None, 0, (), offered, (), (), rank, False, False, None)


def key(state0, state1="SEARCHING", delivered=False, offered=None, channels=()):
    robots = (robot(state0, rank=0), robot(state1, offered, rank=1))
    return ((0,), (1,), robots, (delivered,), channels, ((), ()))


def graph(keys, edges):
    """A graph of ``keys`` (state i is keys[i]) with ``edges[i]`` = [(class, j), ...]."""
    g = Graph()
    for k in keys:
        g.add(k, None)
    for i in range(len(keys)):
        g.expand(i, [(("c", c), j) for c, j in edges.get(i, [])])
    return g


def found(g):
    return {f.prop: f for f in check(g, BEHAVIOUR)}


DONE = key("IDLE", "IDLE", delivered=True)


def test_a_state_without_successors_is_a_deadlock_unless_all_is_delivered():
    g = graph([key("WAITING"), DONE], {0: [(0, 1)]})
    assert "deadlock" not in found(g)  # the delivered state has no successors, as it should
    g = graph([key("WAITING"), key("BLOCKED"), DONE], {0: [(0, 1), (0, 2)]})
    f = found(g)["deadlock"]
    assert f.state == 1


def test_completion_fails_in_a_cycle_that_cannot_reach_delivery():
    a, b, c = key("WAITING"), key("BLOCKED"), key("HELPING")
    # a -> b <-> c, and a -> done: b and c can never finish
    g = graph([a, b, c, DONE], {0: [(0, 1), (1, 3)], 1: [(0, 2)], 2: [(0, 1)]})
    f = found(g)["completion"]
    assert f.message.startswith("2 states") and f.state == 1
    # one way out of the cycle mends it
    g = graph([a, b, c, DONE], {0: [(0, 1), (1, 3)], 1: [(0, 2)], 2: [(0, 1), (2, 3)]})
    assert "completion" not in found(g)


def test_a_cycle_is_a_progress_failure_only_if_a_fair_run_can_keep_to_it():
    a, b = key("WAITING"), key("BLOCKED")
    # a <-> b by class 1; class 2 is enabled in a and only leaves: strong fairness takes it
    g = graph([a, b, DONE], {0: [(1, 1), (2, 2)], 1: [(1, 0)]})
    assert "progress" not in found(g) and "completion" not in found(g)
    # class 2 also taken inside the cycle (b -> a): a fair run may go round forever
    g = graph([a, b, DONE], {0: [(1, 1), (2, 2)], 1: [(2, 0)]})
    f = found(g)["progress"]
    assert set(f.cycle) == {0, 1} and f.cycle[0] == f.cycle[-1] == f.state
    assert "completion" not in found(g)  # completion stays reachable: only fairness sees it


def test_the_fair_part_of_a_component_is_found_inside_an_unfair_one():
    a, b, c = key("WAITING"), key("BLOCKED"), key("HELPING")
    # {a, b, c} is unfair (class 3 in c only leaves); without c, a <-> b by class 1 is fair
    edges = {0: [(1, 1)], 1: [(1, 0), (1, 2)], 2: [(1, 1), (3, 3)]}
    # b -> c is class 1, taken in {a, b}: b stays; the cycle a <-> b is found
    f = found(graph([a, b, c, DONE], edges))["progress"]
    assert set(f.cycle) == {0, 1}
    # with b -> c of its own class, b too is unfair once c is gone: no fair cycle remains
    edges[1] = [(1, 0), (4, 2)]
    assert "progress" not in found(graph([a, b, c, DONE], edges))


def test_a_replier_left_standing_in_a_bottom_component_is_unanswered():
    assert BEHAVIOUR["S-REPLY"] == "stand"
    stuck = key("IDLE", "S-REPLY", delivered=True, offered=(0, 0))
    f = found(graph([stuck], {}))["unanswered"]
    assert f.message.startswith("robot 1 replied")
    # a message on its way to it: the answer may still come
    on_way = key("IDLE", "S-REPLY", True, (0, 0), channels=((0, 1, (REPLY,)),))
    assert "unanswered" not in found(graph([on_way], {}))
    # not a bottom component: the run can still move on to where robot 1 is answered
    free = key("IDLE", "SEARCHING", delivered=True)
    assert "unanswered" not in found(graph([stuck, free], {0: [(1, 1)]}))
    # a bottom cycle through the stuck state is found too
    other = key("SUB-FIN", "S-REPLY", delivered=True, offered=(0, 0))
    f = found(graph([stuck, other], {0: [(1, 1)], 1: [(1, 0)]}))["unanswered"]
    assert f.state == 0
