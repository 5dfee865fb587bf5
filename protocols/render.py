"""Renderers of a :class:`Graph`: a Markdown rule table, a Mermaid and a Graphviz state diagram."""

from __future__ import annotations

from protocols.graph import Graph


def table(graph: Graph) -> str:
    """The rules as a Markdown table, in the paper's (state, event, action, next state) order."""
    lines = [
        f"Rules of `{graph.title}` (H: the paper's rules, X: ours).",
        "",
        "| rule | state | event | action | next state | guard | module |",
        "|---|---|---|---|---|---|---|",
    ]
    for r in graph.rows:
        cells = [r.label, r.state, r.event, r.action, r.next_state, r.guard, r.module]
        lines.append("| " + " | ".join(_cell(c) for c in cells) + " |")
    if graph.kept:
        lines += ["", "Messages with no rule in the current state are dropped, except:", ""]
        lines += [
            f"- `{event}` is kept in {', '.join(where)} until a state with a rule for it is entered"
            for event, where in graph.kept
        ]
    if graph.emits:
        lines += ["", "Messages sent by decisions, commands and effects (besides S-m actions):", ""]
        lines += [f"- `{who}` sends {', '.join(kinds)}" for who, kinds in graph.emits]
    if graph.behaviours:
        lines += ["", "What each state makes a robot do in the world:", ""]
        lines += [f"- `{state}`: {name}" for state, name in graph.behaviours]
    return "\n".join(lines) + "\n"


def mermaid(graph: Graph) -> str:
    """A Mermaid ``stateDiagram-v2`` (renders on GitHub inside a ```mermaid block)."""
    lines = ["stateDiagram-v2"]
    for state in graph.states:
        lines.append(f'    state "{state}" as {_ident(state)}')
    lines.append(f"    [*] --> {_ident(graph.initial)}")
    for edge in graph.edges:
        label = "<br/>".join(edge.labels)
        lines.append(f"    {_ident(edge.source)} --> {_ident(edge.target)}: {label}")
    for state in graph.terminal:
        lines.append(f"    {_ident(state)} --> [*]")
    return "\n".join(lines) + "\n"


def dot(graph: Graph) -> str:
    """A Graphviz DOT digraph."""
    lines = [
        f'digraph "{graph.title}" {{',
        "    rankdir=LR;",
        "    node [shape=box, style=rounded];",
        "    start [shape=point];",
    ]
    for state in graph.states:
        shape = ", peripheries=2" if state in graph.terminal else ""
        lines.append(f'    "{state}"{" [" + shape[2:] + "]" if shape else ""};')
    lines.append(f'    start -> "{graph.initial}";')
    for edge in graph.edges:
        label = "\\n".join(edge.labels).replace('"', '\\"')
        lines.append(f'    "{edge.source}" -> "{edge.target}" [label="{label}"];')
    lines.append("}")
    return "\n".join(lines) + "\n"


RENDERERS = {"table": table, "mermaid": mermaid, "dot": dot}


def _cell(text: str) -> str:
    return text.replace("|", "\\|").replace("~", "\\~") if text else " "


def _ident(state: str) -> str:
    return state.replace("-", "_")
