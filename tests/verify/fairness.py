"""Whether a progress counterexample's printed cycle is one a strongly fair run can follow,
read off the model's own successors (not the explored graph)."""

from __future__ import annotations

from protocols.verify.counterexample import trace
from protocols.verify.model import System


def unfair_classes(system: System, graph, finding) -> set[tuple[object, ...]]:  # type: ignore[no-untyped-def]
    """The classes enabled in some state of a progress finding's printed cycle (read off the
    model's own successors, not the graph) that no step of the printed cycle takes: empty
    for a cycle a strongly fair run can follow forever."""
    _, steps, cycle_from = trace(system, graph, finding)
    taken = {s.transition.cls for s in steps[cycle_from:]}
    enabled: set[tuple[object, ...]] = set()
    for i in finding.cycle:
        key = graph.keys[i]
        enabled |= {t.cls for t in system.successors(key) if system.canonical(t.key) != key}
    return enabled - taken
