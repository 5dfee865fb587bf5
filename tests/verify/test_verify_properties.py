"""The graph properties (deadlock, completion, progress, unanswered) on graphs written here,
each with the smallest graph that breaks it and the smallest change that mends it: the
explorer's graphs test them only through the known-bad scripts."""

from __future__ import annotations

import random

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


def test_the_printed_cycle_takes_every_class_enabled_on_it():
    a, b, c = key("WAITING"), key("BLOCKED"), key("HELPING")
    # a <-> b by class 1 is the shortest cycle through a, but class 2 (a -> c, back by class
    # 1) is enabled in a: a run round a <-> b alone is not fair, so the cycle shown takes it
    g = Graph()
    for k, parent in [(a, None), (b, (0, 0)), (c, (0, 1)), (DONE, None)]:
        g.add(k, parent)  # a first, b and c one step from it: a is the cycle's entry
    for i, out in enumerate([[(1, 1), (2, 2)], [(1, 0)], [(1, 0)], []]):
        g.expand(i, [(("c", cls), j) for cls, j in out])
    f = found(g)["progress"]
    assert f.cycle[0] == f.cycle[-1] == f.state == 0
    hops = list(zip(f.cycle, f.cycle[1:], f.cycle_classes, strict=False))
    assert len(hops) == len(f.cycle_classes) == len(f.cycle) - 1
    assert all((cls, j) in g.edges[i] for i, j, cls in hops)  # each hop is an edge
    enabled = {cls for i in f.cycle for cls, _ in g.edges[i]}
    assert enabled == {("c", 1), ("c", 2)} == set(f.cycle_classes)
    assert f.cycle == (0, 1, 0, 2, 0)  # the shortest cycle, then the detour for class 2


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


def _brute_fair_set_exists(n, edges, finished):
    """Brute force: some set of unfinished states, strongly connected by edges inside it and
    with one at least, in which every class enabled in a member is taken on an edge inside."""
    for mask in range(1, 1 << n):
        s = {i for i in range(n) if mask >> i & 1}
        if any(finished[i] for i in s):
            continue
        inner = [(i, c, j) for i in s for c, j in edges.get(i, []) if j in s]
        if not inner:
            continue
        reach = {i: {i} for i in s}
        for _ in s:  # transitive closure inside s
            for i, _c, j in inner:
                reach[i] |= reach[j]
        if any(not (reach[i] >= s) for i in s):
            continue
        enabled = {c for i in s for c, _ in edges.get(i, [])}
        if enabled <= {c for _, c, _ in inner}:
            return True
    return False


def _brute_unanswered(n, edges, stuck_states):
    """Brute force: the least stuck state from which no other state than those that reach it
    back can be reached (its bottom component), or None."""
    reach = {i: {i} | {j for _, j in edges.get(i, [])} for i in range(n)}
    for _ in range(n):
        for i in range(n):
            reach[i] = set().union(*(reach[j] for j in reach[i]))
    bottom = [i for i in range(n) if all(i in reach[j] for j in reach[i])]
    hits = [i for i in bottom if i in stuck_states]
    return min(hits) if hits else None


def test_progress_and_unanswered_agree_with_brute_force_on_random_graphs():
    import random

    rng = random.Random(7)
    names = ["WAITING", "BLOCKED", "HELPING", "SEARCHING"]
    checked = {"fair": 0, "unfair": 0, "unanswered": 0}
    for _ in range(400):
        n = rng.randint(2, 8)
        finished = [rng.random() < 0.25 for _ in range(n)]
        stuck = {i for i in range(n) if rng.random() < 0.3}
        keys = []
        for i in range(n):
            base = key(
                rng.choice(names),
                "S-REPLY" if i in stuck else "SEARCHING",
                delivered=finished[i],
                offered=(0, 0) if i in stuck else None,
            )
            keys.append(((i,), *base[1:]))  # distinct keys: the scene part numbers them
        edges = {}
        for i in range(n):
            for _ in range(rng.randint(0, 3)):
                j = rng.randrange(n)
                if finished[i] and not finished[j]:
                    continue  # delivered objects stay delivered
                edges.setdefault(i, []).append((rng.randint(1, 3), j))
        f = found(graph(keys, edges))
        fair = _brute_fair_set_exists(
            n, {i: [(("c", c), j) for c, j in e] for i, e in edges.items()}, finished
        )
        assert ("progress" in f) == fair
        if fair:
            checked["fair"] += 1
            cyc = f["progress"]
            hops = list(zip(cyc.cycle, cyc.cycle[1:], cyc.cycle_classes, strict=False))
            g = graph(keys, edges)
            assert all((cls, j) in g.edges[i] for i, j, cls in hops)
            assert {c for i in cyc.cycle for c, _ in g.edges[i]} <= set(cyc.cycle_classes)
            assert not any(finished[i] for i in cyc.cycle)
        else:
            checked["unfair"] += 1
        want = _brute_unanswered(n, edges, stuck)
        assert (f["unanswered"].state if "unanswered" in f else None) == want
        checked["unanswered"] += want is not None
    assert min(checked.values()) > 40, checked  # every outcome met often


def test_completion_counts_the_states_no_path_leads_from_to_delivery_brute_force():
    # random graphs against a search from each state: the states from which no path reaches a
    # delivered state (delivered states lead only to delivered states, as in every model)
    rng = random.Random(5)
    states = ["WAITING", "BLOCKED", "HELPING", "SEARCHING", "IDLE", "S-REPLY", "CARRYING"]
    pool = [key(a, b, delivered=d) for a in states for b in states for d in (False, True)]
    tried = stuck_seen = 0
    for _ in range(300):
        keys = rng.sample(pool, rng.randint(2, 14))
        edges: dict[int, list[tuple[int, int]]] = {}
        for i, k in enumerate(keys):
            to = [j for j in range(len(keys)) if not k[3][0] or keys[j][3][0]]
            picked = rng.sample(to, min(len(to), rng.randint(0, 3)))
            edges[i] = [(rng.randint(0, 2), j) for j in picked]
        stuck = []
        for i in range(len(keys)):
            seen, todo = {i}, [i]
            while todo:
                v = todo.pop()
                for _, j in edges[v]:
                    if j not in seen:
                        seen.add(j)
                        todo.append(j)
            if not any(keys[j][3][0] for j in seen):
                stuck.append(i)
        f = found(graph(keys, edges)).get("completion")
        tried += 1
        if not stuck:
            assert f is None
            continue
        stuck_seen += 1
        assert f is not None and f.message.startswith(f"{len(stuck)} states")
        assert f.state == stuck[0]
    assert tried == 300 and 50 < stuck_seen < 280  # both kinds of graph were tried
