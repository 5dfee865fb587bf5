"""Build a validated :class:`Script` from its syntax: every name resolved, every check run.

All problems found are reported together in one :class:`ScriptError`, each with its location.
The checks (each has a test that makes it fire): unknown states, sets, events, module sets and
protocol sets; events that no module set of the protocol declares it raises; send actions with
no address; decisions, commands and guards with no bound implementation; two rules for one
(state, event) unless the earlier ones are guarded alternatives in one module set; a rule label
used twice in a protocol set; a decision whose declared states differ from those its
implementation may enter; unreachable states; states with no way out that are not declared
terminal (skipped for a protocol set some of whose rules could not be built).
"""

from __future__ import annotations

from collections import defaultdict
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field

from protocols.checks import (
    check_decision_declaration,
    check_decision_rules,
    check_graph,
    check_labels,
)
from protocols.declarations import check_emits, declared_behaviours, declared_emits
from protocols.errors import ScriptError
from protocols.model import (
    Action,
    ActionKind,
    Address,
    Event,
    EventKind,
    Location,
    Rule,
    State,
)
from protocols.protocol_set import ModuleSet, ProtocolSet, Script
from protocols.syntax import ModuleSetSyntax, ScriptSyntax, StateExpr


@dataclass(frozen=True)
class Implementations:
    """The names that have a bound implementation, against which a script is checked."""

    commands: frozenset[str]
    decisions: frozenset[str]  # without the M- prefix
    guards: frozenset[str]
    # decision -> the states it may enter instead of its rule's next state (its ``may_enter``);
    # a decision missing here is not checked at build time, only by the engine at run time.
    decision_states: Mapping[str, frozenset[str]] = field(default_factory=dict, hash=False)
    # ("decision", "M-d") | ("command", "name") | ("effect", "R-m") -> the message kinds the
    # implementation may send; one that sends nothing need not be listed
    emits: Mapping[tuple[str, str], frozenset[str]] = field(default_factory=dict, hash=False)


class _Problems:
    def __init__(self) -> None:
        self.items: dict[tuple[str, int, int, str], tuple[Location | None, str]] = {}

    def add(self, location: Location | None, message: str) -> None:
        key = (
            (location.file, location.line, location.column, message)
            if location
            else ("", 0, 0, message)
        )
        self.items.setdefault(key, (location, message))

    def raise_if_any(self) -> None:
        if self.items:
            raise ScriptError([self.items[k] for k in sorted(self.items)])


def build(syntax: ScriptSyntax, impl: Implementations) -> Script:
    """Resolve and validate ``syntax``; raise ScriptError listing every problem."""
    return _Builder(syntax, impl).build()


class _Builder:
    def __init__(self, syntax: ScriptSyntax, impl: Implementations) -> None:
        self.s = syntax
        self.impl = impl
        self.p = _Problems()
        self.states: dict[str, State] = {}
        self.sets: dict[str, frozenset[State]] = {}
        self.decision_lines: dict[str, Location] = {}  # decision -> its "may enter" line
        self.incomplete: set[str] = set()  # module sets some of whose rules could not be built
        self.partial: set[str] = set()  # protocol sets some of whose module sets are unknown
        self.initial_known = True  # False when the initial state is missing or unknown

    def build(self) -> Script:
        self._states()
        self._sets()
        initial = self._initial()
        self.initial_known = initial is not None
        terminal = frozenset(self._known_state(n, loc) for n, loc in self.s.terminal) - {None}
        sends = self._sends()
        decisions = self._decisions()
        keep = self._fates()
        behaviours = declared_behaviours(self.s, self.states, self.p.add)
        emits = declared_emits(self.s, self.impl, self.p.add)
        module_sets = {m.name: self._module_set(m) for m in self._unique_module_sets()}
        for ms in module_sets.values():
            check_labels((ms,), self.p.add)
        protocols = {}
        for name, parts, loc in self.s.protocols:
            if name in protocols:
                self.p.add(loc, f"protocol set {name!r} is declared twice")
                continue
            chosen = self._protocol_parts(name, parts, module_sets)
            protocols[name] = ProtocolSet(
                name=name,
                module_sets=chosen,
                states=tuple(self.states.values()),
                initial=initial or State("?"),
                terminal=frozenset(t for t in terminal if t is not None),
                state_sets=dict(self.sets),
                sends=sends,
                decision_targets=decisions,
                keep=keep,
                location=loc,
                table=self._table(chosen),
                behaviours=behaviours,
                emits=emits,
                state_locations={n: loc for n, loc in self.s.states},
            )
        if not self.s.protocols:
            self.p.add(Location(self.s.file, 1, 1), "the script declares no protocol set")
        for ps in protocols.values():
            self._check_protocol(ps)
        assignment = self._assignment(protocols)
        self.p.raise_if_any()
        return Script(
            name=self.s.name or _stem(self.s.file),
            title=self.s.title or "",
            file=self.s.file,
            protocol_sets=protocols,
            assignment=assignment,
        )

    # -- declarations -------------------------------------------------------------------------
    def _states(self) -> None:
        for name, loc in self.s.states:
            if name in self.states:
                self.p.add(loc, f"state {name} is declared twice")
            self.states[name] = State(name)
        if not self.s.states:
            self.p.add(Location(self.s.file, 1, 1), "the script declares no states")

    def _sets(self) -> None:
        for name, members, loc in self.s.sets:
            if name in self.states or name in self.sets:
                self.p.add(loc, f"state set {name} clashes with a state or set of that name")
                continue
            resolved = [self._known_state(m, loc) for m in members]
            self.sets[name] = frozenset(s for s in resolved if s is not None)

    def _known_state(self, name: str, loc: Location) -> State | None:
        if name in self.states:
            return self.states[name]
        known = ", ".join(self.states) or "none declared"
        self.p.add(loc, f"unknown state {name}; declared states: {known}")
        return None

    def _initial(self) -> State | None:
        if self.s.initial is None:
            self.p.add(Location(self.s.file, 1, 1), "the script declares no initial state")
            return None
        return self._known_state(*self.s.initial)

    def _sends(self) -> dict[str, Address]:
        out: dict[str, Address] = {}
        for text, address, loc in self.s.sends:
            action = Action.parse(text)
            if action.kind is not ActionKind.SEND:
                self.p.add(loc, f"send declares {text}, which is not an S-message action")
            elif action.name in out:
                self.p.add(loc, f"{text} has two send declarations")
            else:
                out[action.name] = Address(address)
        return out

    def _decisions(self) -> dict[str, frozenset[State]]:
        out: dict[str, frozenset[State]] = {}
        for text, targets, loc in self.s.decisions:
            action = Action.parse(text)
            if action.kind is not ActionKind.DECIDE:
                self.p.add(loc, f"decision declares {text}, which is not an M-decision")
                continue
            if action.name in self.decision_lines:
                first = self.decision_lines[action.name]
                self.p.add(loc, f"{text} has two 'may enter' declarations; first at {first}")
                continue
            self.decision_lines[action.name] = loc
            states = [self._known_state(t, loc) for t in targets]
            out[action.name] = frozenset(s for s in states if s is not None)
            check_decision_declaration(action.name, targets, self.impl, loc, self.p.add)
        return out

    def _fates(self) -> dict[Event, frozenset[State]]:
        out: dict[Event, frozenset[State]] = {}
        for fate in self.s.fates:
            event = self._event(fate.event, fate.location)
            if event is None:
                continue
            if event.kind is not EventKind.RECEIVED:
                self.p.add(fate.location, f"only message events (R-) have a fate; {event} is not")
                continue
            if fate.keep:
                where = (
                    self._resolve(fate.where)[0] if fate.where else frozenset(self.states.values())
                )
                out[event] = out.get(event, frozenset()) | where
            else:
                out.pop(event, None)
        return out

    def _event(self, text: str, loc: Location) -> Event | None:
        try:
            return Event.parse(text)
        except ValueError as exc:
            self.p.add(loc, str(exc))
            return None

    def _resolve(self, expr: StateExpr) -> tuple[frozenset[State], bool]:
        """The states ``expr`` selects, and whether all its names were known."""
        chosen: set[State] = set()
        known_all = True
        for name in expr.names:
            if name in self.sets:
                chosen |= self.sets[name]
            elif name in self.states:
                chosen.add(self.states[name])
            else:
                known_all = False
                known = ", ".join([*self.states, *self.sets])
                self.p.add(expr.location, f"unknown state or state set {name}; known: {known}")
        if expr.complement:
            return frozenset(self.states.values()) - chosen, known_all
        return frozenset(chosen), known_all

    # -- module sets and protocol sets ----------------------------------------------------------
    def _unique_module_sets(self) -> Iterable[ModuleSetSyntax]:
        seen: set[str] = set()
        for m in self.s.modulesets:
            if m.name in seen:
                self.p.add(m.location, f"module set {m.name!r} is declared twice")
                continue
            seen.add(m.name)
            yield m

    def _module_set(self, m: ModuleSetSyntax) -> ModuleSet:
        raises = frozenset(e for e in (self._event(t, loc) for t, loc in m.raises) if e is not None)
        order = [s for s in self.states.values()]
        rules: list[Rule] = []
        for index, r in enumerate(m.rules, start=1):
            event = self._event(r.event, r.event_location)
            action = Action.parse(r.action)
            target = None
            if r.target is not None:
                target = self._known_state(r.target, r.target_location)
                if target is None:
                    self.incomplete.add(m.name)
                    continue
            members, known_all = self._resolve(r.state)
            if not members and known_all:  # an unknown name has been reported already
                self.p.add(r.state.location, f"state expression {r.state} selects no state")
            if event is None or not known_all:
                self.incomplete.add(m.name)
            if event is None:
                continue
            for state in sorted(members, key=order.index):
                rules.append(
                    Rule(
                        state=state,
                        event=event,
                        action=action,
                        next_state=target,
                        module=m.module,
                        label=r.label or f"{m.name}#{index}",
                        written_state=str(r.state),
                        location=r.location,
                        guard=r.guard,
                    )
                )
        return ModuleSet(m.name, m.module, raises, tuple(rules), m.rules, m.location)

    def _protocol_parts(
        self, name: str, parts: tuple[tuple[str, Location], ...], known: dict[str, ModuleSet]
    ) -> tuple[ModuleSet, ...]:
        chosen: list[ModuleSet] = []
        for part, loc in parts:
            if part not in known:
                self.p.add(loc, f"unknown module set {part!r}; declared: {', '.join(known)}")
                self.partial.add(name)
                continue
            ms = known[part]
            if any(c.module == ms.module for c in chosen):
                self.p.add(loc, f"protocol set {name!r} loads two module sets into {ms.module}")
                continue
            chosen.append(ms)
        return tuple(chosen)

    @staticmethod
    def _table(module_sets: tuple[ModuleSet, ...]) -> dict[State, dict[Event, tuple[Rule, ...]]]:
        table: dict[State, dict[Event, tuple[Rule, ...]]] = defaultdict(dict)
        for ms in module_sets:
            for rule in ms.rules:
                row = table[rule.state]
                row[rule.event] = (*row.get(rule.event, ()), rule)
        return dict(table)

    def _check_protocol(self, ps: ProtocolSet) -> None:
        raised = ps.events
        for rule in ps.rules:
            self._check_rule(ps, rule, raised)
        check_labels(ps.module_sets, self.p.add)
        check_emits(ps, raised, self.impl, self.p.add)
        check_decision_rules(ps, self.impl.decision_states, self.decision_lines, self.p.add)
        # A protocol set that names an unknown module set lacks the events that one raises:
        # "no module raises" would follow from the misspelt name, not add to it.
        whole = ps.name not in self.partial
        for event in ps.keep:
            if whole and event not in raised:
                self.p.add(ps.location, f"{ps.name}: keep names {event}, which no module raises")
        for state, row in ps.table.items():
            for event, rules in row.items():
                self._check_alternatives(ps, state, event, rules)
        # A rule dropped for an unknown name, a module set the protocol set names but nobody
        # declared, or an unknown initial state leaves the graph without its edges or its
        # start: its verdicts (unreachable, no way out) would follow from the first mistake,
        # not add to it.
        complete = not any(ms.name in self.incomplete for ms in ps.module_sets)
        if complete and whole and self.initial_known:
            check_graph(ps, {n: loc for n, loc in self.s.states}, self.p.add)

    def _check_rule(self, ps: ProtocolSet, rule: Rule, raised: frozenset[Event]) -> None:
        where = rule.location
        if rule.event not in raised and ps.name not in self.partial:
            declared = ", ".join(sorted(str(e) for e in raised))
            self.p.add(
                where,
                f"{rule.label}: event {rule.event} is not raised by any module set "
                f"of protocol set {ps.name!r} (raised: {declared})",
            )
        act = rule.action
        if act.kind is ActionKind.SEND and act.name not in ps.sends:
            self.p.add(where, f"{rule.label}: {act} has no 'send {act} to all|others|sender' line")
        elif (
            act.kind is ActionKind.SEND
            and ps.sends[act.name] is Address.SENDER
            and rule.event.kind is not EventKind.RECEIVED
        ):
            self.p.add(
                where,
                f"{rule.label}: {act} is sent to the sender, but {rule.event} is "
                f"not a message event and has no sender",
            )
        if act.kind is ActionKind.DECIDE and act.name not in self.impl.decisions:
            known = ", ".join(f"M-{d}" for d in sorted(self.impl.decisions))
            self.p.add(where, f"{rule.label}: decision {act} has no implementation; known: {known}")
        if act.kind is ActionKind.COMMAND and act.name not in self.impl.commands:
            known = ", ".join(sorted(self.impl.commands))
            self.p.add(
                where, f"{rule.label}: command {act.name!r} has no implementation; known: {known}"
            )
        if rule.guard is not None and rule.guard not in self.impl.guards:
            known = ", ".join(sorted(self.impl.guards))
            self.p.add(
                where, f"{rule.label}: guard {rule.guard!r} has no implementation; known: {known}"
            )

    def _check_alternatives(
        self, ps: ProtocolSet, state: State, event: Event, rules: tuple[Rule, ...]
    ) -> None:
        if len(rules) < 2:
            return
        first = rules[0]
        for later in rules[1:]:
            if later.module != first.module:
                self.p.add(
                    later.location,
                    f"{later.label} and {first.label} ({first.location}) "
                    f"both handle ({state}, {event}) in different modules",
                )
        for earlier in rules[:-1]:
            if earlier.guard is None:
                other = rules[-1]
                self.p.add(
                    other.location,
                    f"{other.label} and {earlier.label} "
                    f"({earlier.location}) both handle ({state}, {event}); order them by "
                    f"giving every rule but the last an 'if GUARD'",
                )

    def _assignment(
        self, protocols: dict[str, ProtocolSet]
    ) -> tuple[tuple[frozenset[int] | None, str], ...]:
        out: list[tuple[frozenset[int] | None, str]] = []
        taken: set[int] = set()
        for robots, name, loc in self.s.robots:
            if name not in protocols:
                self.p.add(loc, f"unknown protocol set {name!r}; declared: {', '.join(protocols)}")
                continue
            if robots is None:
                if any(r is None for r, _ in out):
                    self.p.add(loc, "two 'robots all use' lines")
                out.append((None, name))
                continue
            if taken & set(robots):
                self.p.add(loc, f"robots {sorted(taken & set(robots))} are assigned twice")
            taken |= set(robots)
            out.append((frozenset(robots), name))
        if not any(r is None for r, _ in out):
            if len(protocols) == 1:
                out.append((None, next(iter(protocols))))
            elif protocols:
                self.p.add(
                    Location(self.s.file, 1, 1),
                    "several protocol sets and no 'robots all use NAME' line",
                )
        return tuple(out)


def _stem(file: str) -> str:
    base = file.rsplit("/", 1)[-1]
    return base[:-4] if base.endswith(".ost") else base
