"""The explored graph's storage against plain Python containers: every key stored once, numbered
in order of arrival, found again by value, whatever the order and however often the index grows."""

from __future__ import annotations

import random

import pytest

from protocols.verify.explore import Graph


def _keys(seed: int, n: int) -> list[tuple[object, ...]]:
    """``n`` keys of six parts drawn from small pools, so parts repeat and keys collide often."""
    rng = random.Random(seed)
    robots = [
        tuple((f"S{a}", b) for a, b in zip(range(3), rng.sample(range(9), 3), strict=True))
        for _ in range(40)
    ]
    return [
        (
            (0, 1),
            (2, rng.randint(1, 2)),
            rng.choice(robots),
            (rng.random() < 0.5, rng.random() < 0.5),
            tuple(sorted(rng.sample(range(6), rng.randint(0, 3)))),
            ((), (rng.randint(0, 2),)),
        )
        for _ in range(n)
    ]


def test_each_key_gets_one_number_in_order_of_arrival_and_is_found_again() -> None:
    for seed in range(4):
        keys = _keys(seed, 3_000)  # about 1,900 distinct: the index grows 8 times
        g = Graph()
        oracle: dict[tuple[object, ...], int] = {}
        for k in keys:
            i, new = g.add(k, None)
            assert new == (k not in oracle)
            assert i == oracle.setdefault(k, len(oracle))
        assert g.size == len(oracle) > 1_000
        for k, i in oracle.items():
            assert g.find(k) == i
            assert g.key(i) == k
        # keys never added: unknown parts, and known parts in a new combination
        assert g.find(((9,), *keys[0][1:])) is None
        stored = set(oracle)
        fresh = [k for k in _keys(seed + 100, 2_000) if k not in stored]
        assert len(fresh) > 100
        assert all(g.find(k) is None for k in fresh)


def test_a_graph_with_no_state_finds_nothing() -> None:
    g = Graph()
    assert g.find(_keys(0, 1)[0]) is None
    assert g.size == 0


def test_parents_and_classes_past_a_byte_are_kept_whole() -> None:
    # transition indices and classes are stored in bytes until one needs more
    keys = list(dict.fromkeys(_keys(7, 800)))
    g = Graph()
    g.add(keys[0], None)
    parents = {}
    for n, k in enumerate(keys[1:], start=1):
        parents[n] = (0, 3 * n)  # transition indices from 3 to past 255
        assert g.add(k, parents[n]) == (n, True)
    edges = [((f"class {c}",), 1 + c % (len(keys) - 1)) for c in range(700)]
    g.expand(0, edges)
    assert max(p[1] for p in parents.values()) > 255 and len(edges) > 255
    assert g.parent[0] is None
    assert [g.parent[n] for n in parents] == list(parents.values())
    assert g.edges[0] == edges
    assert list(g.targets(0)) == [j for _, j in edges]


def test_a_graph_full_refuses_a_new_state_and_changes_nothing(monkeypatch) -> None:
    from protocols.verify import explore as module

    keys = list(dict.fromkeys(_keys(3, 50)))
    monkeypatch.setattr(module, "MAX_STATES", 5)
    g = Graph()
    for k in keys[:5]:
        g.add(k, None)
    with pytest.raises(OverflowError, match=r"at most 5 states .*--max-states"):
        g.add(keys[5], (0, 0))
    assert g.size == 5 and g.find(keys[5]) is None
    assert g.add(keys[2], (0, 0)) == (2, False)  # a state it holds is still found
    assert [g.key(i) for i in range(5)] == keys[:5]
