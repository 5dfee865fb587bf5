"""The declarations that make a script hold its whole protocol: what each state does in the
world (``behaviour NAME for STATES``) and what decisions, commands and effects send
(``decision M-d sends K``, ``command C sends K``, ``on R-m sends K``), checked against the
implementations; and the message vocabulary every raised R- event must belong to."""

from __future__ import annotations

from collections.abc import Callable, Mapping
from typing import TYPE_CHECKING

from protocols.model import BEHAVIOURS, Action, ActionKind, Event, EventKind, Location, State
from protocols.protocol_set import ProtocolSet
from protocols.syntax import ScriptSyntax

if TYPE_CHECKING:  # the builder imports this module
    from protocols.builder import Implementations

Add = Callable[[Location | None, str], None]


def declared_behaviours(s: ScriptSyntax, states: Mapping[str, State], add: Add) -> dict[State, str]:
    """Each state's behaviour; unknown behaviour names, unknown states and a state given two
    behaviours are reported."""
    out: dict[State, str] = {}
    where: dict[State, Location] = {}
    for name, members, loc in s.behaviours:
        if name not in BEHAVIOURS:
            known = ", ".join(BEHAVIOURS)
            add(loc, f"unknown behaviour {name}; the documented behaviours: {known}")
            continue
        for state_name, at in members:
            state = states.get(state_name)
            if state is None:
                known = ", ".join(states) or "none declared"
                add(at, f"unknown state {state_name}; declared states: {known}")
                continue
            if state in out:
                add(at, f"state {state} has two behaviours: {out[state]} at {where[state]}")
                continue
            out[state], where[state] = name, at
    return out


def declared_emits(
    s: ScriptSyntax, impl: Implementations, add: Add
) -> dict[tuple[str, str], frozenset[str]]:
    """What each decision, command and effect is declared to send; a declaration must name
    exactly what its implementation sends."""
    out: dict[tuple[str, str], frozenset[str]] = {}
    lines: dict[tuple[str, str], Location] = {}
    for what, name, kinds, loc in s.emits:
        key = (what, name)
        if what == "decision" and Action.parse(name).kind is not ActionKind.DECIDE:
            add(loc, f"decision declares {name}, which is not an M-decision")
            continue
        if what == "effect":
            try:
                event = Event.parse(name)
            except ValueError as exc:
                add(loc, str(exc))
                continue
            if event.kind is not EventKind.RECEIVED:
                add(loc, f"'on {name} sends': only message events (R-) have effects here")
                continue
        if key in out:
            add(loc, f"{what} {name} has two 'sends' lines; first at {lines[key]}")
            continue
        out[key], lines[key] = frozenset(kinds), loc
        does = impl.emits.get(key, frozenset())
        if set(kinds) != does:
            said = ", ".join(sorted(does)) or "nothing"
            add(
                loc,
                f"{what} {name} sends {', '.join(kinds)}, but its implementation sends "
                f"{said}; write exactly what it sends",
            )
    return out


def check_emits(ps: ProtocolSet, raised: frozenset[Event], impl: Implementations, add: Add) -> None:
    """Every message the implementation of a rule's decision, command or event effect may
    send is declared in the script (reported at the rule)."""
    for rule in ps.rules:
        act = rule.action
        key = (
            ("decision", act.label)
            if act.kind is ActionKind.DECIDE
            else ("command", act.name)
            if act.kind is ActionKind.COMMAND
            else None
        )
        for k in (key, ("effect", rule.event.label)):
            wanted = impl.emits.get(k) if k is not None else None
            if k is None or not wanted or k in ps.emits:
                continue
            what = k[0] if k[0] != "effect" else "the effect of"
            line = "on" if k[0] == "effect" else k[0]
            add(
                rule.location,
                f"{rule.label}: {what} {k[1]} sends {', '.join(sorted(wanted))}, but the "
                f"script has no '{line} {k[1]} sends {', '.join(sorted(wanted))}' line",
            )
