"""Checks of a built protocol set that need all of its module sets: rule labels, the states
decisions may enter, and the state graph (reachability, ways out).

Each check reports through ``add(location, message)``; the builder collects the findings.
"""

from __future__ import annotations

from collections import defaultdict
from collections.abc import Callable, Iterable, Mapping
from typing import TYPE_CHECKING

from protocols.model import ActionKind, Location, State
from protocols.protocol_set import ModuleSet, ProtocolSet
from protocols.syntax import RuleSyntax

if TYPE_CHECKING:  # the builder imports this module
    from protocols.builder import Implementations

Add = Callable[[Location | None, str], None]


def check_labels(module_sets: Iterable[ModuleSet], add: Add) -> None:
    """Every written rule label is used once: within a module set, and across the module sets
    of one protocol set (a trace or a rule table names a rule by its label alone). Reported at
    the later rule, naming the first."""
    first: dict[str, tuple[RuleSyntax, ModuleSet]] = {}
    for ms in module_sets:
        for rule in ms.written:
            if rule.label is None:
                continue
            if rule.label not in first:
                first[rule.label] = (rule, ms)
                continue
            earlier, owner = first[rule.label]
            where = "" if owner is ms else f" of module set {owner.name}"
            add(
                rule.location,
                f"rule label {rule.label} is used twice: first by the rule at "
                f"{earlier.location}{where}; labels must be unique within a protocol set",
            )


def check_decision_rules(
    ps: ProtocolSet,
    may_enter: Mapping[str, frozenset[str]],
    declared: Mapping[str, Location],
    add: Add,
) -> None:
    """A rule whose decision can enter a state of its own needs a ``decision M-d may enter``
    line: without one, the engine would refuse that state at run time."""
    for rule in ps.rules:
        act = rule.action
        needs = may_enter.get(act.name) if act.kind is ActionKind.DECIDE else None
        if not needs or act.name in declared:
            continue
        names = ", ".join(sorted(needs))
        add(
            rule.location,
            f"{rule.label}: {act} may enter {names} instead of the rule's next state, but the "
            f"script has no 'decision {act} may enter {names}' line",
        )


def check_decision_declaration(
    decision: str, written: tuple[str, ...], impl: Implementations, where: Location, add: Add
) -> None:
    """A ``decision M-d may enter S1, S2`` line names a decision that has an implementation,
    and exactly the states that implementation can enter (its ``may_enter``): no fewer (the
    engine would refuse the others at run time), no more (they would make states look
    reachable that are not). A decision whose implementation does not say is not checked."""
    if decision not in impl.decisions:
        known = ", ".join(f"M-{d}" for d in sorted(impl.decisions))
        add(where, f"decision M-{decision} has no implementation; known: {known}")
        return
    needs = impl.decision_states.get(decision)
    if needs is None or set(written) == needs:
        return
    if needs:
        wanted = f"write 'decision M-{decision} may enter {', '.join(sorted(needs))}'"
    else:
        wanted = "remove this line"
    add(
        where,
        f"decision M-{decision} may enter {', '.join(written)}, but its implementation may "
        f"enter {', '.join(sorted(needs)) or 'no state of its own'}; {wanted}",
    )


def check_graph(ps: ProtocolSet, declared: Mapping[str, Location], add: Add) -> None:
    """Every state is reachable from the initial state, and has a way out or is terminal.

    A finding about a state declared in another file (an included one) is reported at the
    protocol set's own line, which the user wrote, naming where the state was declared.
    """
    edges: dict[State, set[State]] = defaultdict(set)
    for rule in ps.rules:
        edges[rule.state] |= ps.enters(rule)
    reached = {ps.initial}
    frontier = [ps.initial]
    while frontier:
        for nxt in edges[frontier.pop()]:
            if nxt not in reached:
                reached.add(nxt)
                frontier.append(nxt)
    for state in ps.states:
        at = declared.get(state.name)
        name = f"state {state}"
        if at is not None and at.file != ps.location.file:
            name, at = f"state {state} (declared at {at})", ps.location
        if state not in reached:
            add(at, f"{ps.name}: {name} is unreachable from the initial state {ps.initial}")
        elif not (edges[state] - {state}) and state not in ps.terminal:
            add(at, f"{ps.name}: {name} has no way out; declare it 'terminal' if that is intended")
