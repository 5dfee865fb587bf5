"""benchmarks.verify_quotient: the coarsest strong bisimulation of a scene's graph, against
hand-worked graphs and a brute-force greatest fixpoint over pairs of states."""

from __future__ import annotations

import pytest

from benchmarks import verify_quotient
from benchmarks.verify_quotient import coarsest_bisimulation
from protocols import load
from protocols.verify.run import verify


def _classes(blocks: list[int]) -> set[frozenset[int]]:
    out: dict[int, set[int]] = {}
    for i, b in enumerate(blocks):
        out.setdefault(b, set()).add(i)
    return {frozenset(v) for v in out.values()}


@pytest.mark.parametrize(
    ("steps", "labels", "classes"),
    [
        # a chain: each state is its own distance from the end
        ([[(0, 1)], [(0, 2)], []], [0, 0, 0], [{0}, {1}, {2}]),
        # two ends alike: they merge, the fork stays apart
        ([[(0, 1), (0, 2)], [], []], [0, 0, 0], [{0}, {1, 2}]),
        # the same ends told apart by their labels
        ([[(0, 1), (0, 2)], [], []], [0, 0, 1], [{0}, {1}, {2}]),
        # steps of different classes into one state: the two sources differ
        ([[("a", 2)], [("b", 2)], []], [0, 0, 0], [{0}, {1}, {2}]),
        # a two-state cycle and a self-loop run forever alike
        ([[(0, 1)], [(0, 0)], [(0, 2)]], [0, 0, 0], [{0, 1, 2}]),
        # a state that may stop or go on is not one that must go on
        ([[(0, 0), (0, 1)], [], [(0, 2)]], [0, 0, 0], [{0}, {1}, {2}]),
    ],
)
def test_hand_worked_graphs(steps, labels, classes) -> None:
    assert _classes(coarsest_bisimulation(steps, labels)) == {frozenset(c) for c in classes}


def _greatest_fixpoint(steps, labels) -> set[frozenset[int]]:
    """Bisimilarity by brute force: every pair of equal labels, pairs removed while one
    state has a step the other cannot match into a pair still related."""
    n = len(labels)
    related = {(i, j) for i in range(n) for j in range(n) if labels[i] == labels[j]}

    def matched(i: int, j: int) -> bool:
        return all(any(b == a and (x, y) in related for b, y in steps[j]) for a, x in steps[i])

    changed = True
    while changed:
        changed = False
        for i, j in list(related):
            if not (matched(i, j) and matched(j, i)):
                related.discard((i, j))
                changed = True
    return {frozenset(j for j in range(n) if (i, j) in related) for i in range(n)}


@pytest.mark.parametrize("scene", [[(0, 1)], [(0, 1), (1, 1)]])
@pytest.mark.parametrize("fair", [True, False])
def test_a_scenes_quotient_is_bisimilarity_by_brute_force(scene, fair) -> None:
    g = verify(load("hcp"), 2, len(scene), 1, scene=scene).last
    steps = [[(c if fair else 0, j) for c, j in g.edges[i]] for i in range(g.size)]
    labels = [g.part(i, 3) for i in range(g.size)]
    assert _classes(coarsest_bisimulation(steps, labels)) == _greatest_fixpoint(steps, labels)


def test_the_command_line_prints_both_quotients(capsys: pytest.CaptureFixture[str]) -> None:
    assert verify_quotient.main(["hcp", "--robots", "2", "--scene", "0:1"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[1] == "states 80, edges 140"
    assert lines[2] == "classes with fairness classes: 80 (1.00 states a class)"
    assert lines[3] == "classes without fairness classes: 27 (2.96 states a class)"
    assert verify_quotient.main(["hcp", "--robots", "2", "--scene", "0"]) == 2
