"""One intermediate representation of a protocol set (or one module set) for every renderer."""

from __future__ import annotations

from dataclasses import dataclass

from protocols.model import ActionKind
from protocols.protocol_set import ProtocolSet


@dataclass(frozen=True)
class Row:
    """A rule as the script wrote it (state sets unexpanded)."""

    label: str
    state: str
    event: str
    action: str
    next_state: str
    guard: str
    module: str


@dataclass(frozen=True)
class Edge:
    """A change of state, with the rules that cause it (``label: event / action``)."""

    source: str
    target: str
    labels: tuple[str, ...]


@dataclass(frozen=True)
class Graph:
    title: str
    states: tuple[str, ...]
    initial: str
    terminal: tuple[str, ...]
    rows: tuple[Row, ...]
    edges: tuple[Edge, ...]
    kept: tuple[tuple[str, tuple[str, ...]], ...]  # message event -> states where it is kept
    # what a decision, command or effect sends: ("decision M-d", ("reply",)), ...
    emits: tuple[tuple[str, tuple[str, ...]], ...] = ()
    behaviours: tuple[tuple[str, str], ...] = ()  # (state, behaviour) in state order


def graph_of(protocol: ProtocolSet, module: str | None = None) -> Graph:
    """The graph of ``protocol``, or of the module set it loads into ``module``."""
    module_sets = protocol.module_sets if module is None else (protocol.module_set(module),)
    order = [s.name for s in protocol.states]
    rows = tuple(
        Row(
            label=r.label or "",
            state=str(r.state),
            event=r.event,
            action=" ".join(r.action.split()),
            next_state=r.target or "-",
            guard=r.guard or "",
            module=ms.module,
        )
        for ms in module_sets
        for r in ms.written
    )
    grouped: dict[tuple[str, str], list[str]] = {}
    for ms in module_sets:
        for rule in ms.rules:
            # a rule naming its own state re-enters it (a self-loop is drawn); a decision
            # that may stay does not
            targets = [rule.next_state] if rule.next_state is not None else []
            if rule.action.kind is ActionKind.DECIDE:
                targets += [
                    s
                    for s in sorted(
                        protocol.decision_targets.get(rule.action.name, ()),
                        key=lambda s: order.index(s.name),
                    )
                    if s != rule.state
                ]
            for target in targets:
                label = f"{rule.label}: {rule.event} / {rule.action}"
                if rule.guard:
                    label += f" [{rule.guard}]"
                labels = grouped.setdefault((rule.state.name, target.name), [])
                if label not in labels:
                    labels.append(label)
    edges = tuple(
        Edge(s, t, tuple(labels))
        for (s, t), labels in sorted(
            grouped.items(), key=lambda kv: (order.index(kv[0][0]), order.index(kv[0][1]))
        )
    )
    used = {e.source for e in edges} | {e.target for e in edges}
    states = tuple(n for n in order if module is None or n in used)
    kept = tuple(
        (str(event), tuple(sorted((s.name for s in where), key=order.index)))
        for event, where in sorted(protocol.keep.items(), key=lambda kv: str(kv[0]))
    )
    title = protocol.name if module is None else f"{protocol.name} / {module}"
    return Graph(
        title=title,
        states=states,
        initial=protocol.initial.name,
        terminal=tuple(s.name for s in protocol.states if s in protocol.terminal),
        rows=rows,
        edges=edges,
        kept=kept if module is None else (),
        emits=tuple(
            (f"{'on' if what == 'effect' else what} {name}", tuple(sorted(kinds)))
            for (what, name), kinds in sorted(protocol.emits.items())
        )
        if module is None
        else (),
        behaviours=tuple(
            (s.name, protocol.behaviours[s]) for s in protocol.states if s in protocol.behaviours
        )
        if module is None
        else (),
    )
