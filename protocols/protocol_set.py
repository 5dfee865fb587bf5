"""Module sets, protocol sets and scripts: the built, validated form of a script file."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field

from protocols.model import ActionKind, Address, Event, EventKind, Fate, Location, Rule, State
from protocols.syntax import RuleSyntax


@dataclass(frozen=True)
class ModuleSet:
    """The rules one functional module runs, and the events that module declares it raises."""

    name: str
    module: str  # the functional module it is loaded into: search, motion, cooperation, ...
    raises: frozenset[Event]
    rules: tuple[Rule, ...]  # expanded: one per concrete state
    written: tuple[RuleSyntax, ...]  # as the script wrote them, for the rule table
    location: Location


@dataclass(frozen=True)
class ProtocolSet:
    """All rules of one robot: a named combination of module sets sharing one state.

    ``table[state][event]`` holds the rules for that pair in firing order (several only when
    they are guarded alternatives); ``handled[state]`` is the set of events with a rule there.
    """

    name: str
    module_sets: tuple[ModuleSet, ...]
    states: tuple[State, ...]
    initial: State
    terminal: frozenset[State]
    state_sets: Mapping[str, frozenset[State]]
    sends: Mapping[str, Address]  # message kind -> address, for plain S-m actions
    decision_targets: Mapping[str, frozenset[State]]  # M-d -> states it may enter instead
    keep: Mapping[Event, frozenset[State]]  # message events deferred in these states
    location: Location
    table: Mapping[State, Mapping[Event, tuple[Rule, ...]]] = field(repr=False)
    # state -> its declared world behaviour (a name of model.BEHAVIOURS); states without a
    # ``behaviour`` line are missing (a world that runs the script reports them)
    behaviours: Mapping[State, str] = field(default_factory=dict)
    # ("decision", "M-d") | ("command", "name") | ("effect", "R-m") -> message kinds it may send
    emits: Mapping[tuple[str, str], frozenset[str]] = field(default_factory=dict)
    state_locations: Mapping[str, Location] = field(default_factory=dict, repr=False)

    @property
    def message_kinds(self) -> frozenset[str]:
        """The message vocabulary: every kind a rule, decision, command or effect may send."""
        return frozenset(self.sends) | frozenset(k for ks in self.emits.values() for k in ks)

    def sends_of(self, rule: Rule) -> frozenset[str]:
        """The message kinds firing ``rule`` may send: its S-m, or what its decision or command
        declares, plus what the effect of its event declares."""
        act = rule.action
        out: frozenset[str] = frozenset()
        if act.kind is ActionKind.SEND:
            out = frozenset({act.name})
        elif act.kind is ActionKind.DECIDE:
            out = self.emits.get(("decision", act.label), frozenset())
        elif act.kind is ActionKind.COMMAND:
            out = self.emits.get(("command", act.name), frozenset())
        return out | self.emits.get(("effect", rule.event.label), frozenset())

    def enters(self, rule: Rule) -> frozenset[State]:
        """The states firing ``rule`` may take the robot to: its next state, and every state
        its decision may enter instead (``decision M-d may enter``); empty when it stays."""
        out = frozenset() if rule.next_state is None else frozenset({rule.next_state})
        if rule.action.kind is ActionKind.DECIDE:
            out |= self.decision_targets.get(rule.action.name, frozenset())
        return out

    @property
    def rules(self) -> tuple[Rule, ...]:
        return tuple(r for m in self.module_sets for r in m.rules)

    @property
    def events(self) -> frozenset[Event]:
        return frozenset(e for m in self.module_sets for e in m.raises)

    @property
    def modules(self) -> tuple[str, ...]:
        return tuple(m.module for m in self.module_sets)

    def module_set(self, module: str) -> ModuleSet:
        for m in self.module_sets:
            if m.module == module:
                return m
        raise KeyError(f"protocol set {self.name!r} has no module {module!r}; has {self.modules}")

    def fate(self, event: Event, state: State) -> Fate:
        """What happens to ``event`` arriving in ``state`` where no rule handles it."""
        if event.kind is EventKind.RECEIVED and state in self.keep.get(event, frozenset()):
            return Fate.KEEP
        return Fate.DROP


@dataclass(frozen=True)
class Script:
    """A script P = {R_1..R_n}: its protocol sets and which robots start with which."""

    name: str
    title: str
    file: str
    protocol_sets: Mapping[str, ProtocolSet]
    assignment: tuple[tuple[frozenset[int] | None, str], ...]  # None selects every robot

    @property
    def default(self) -> ProtocolSet:
        """The protocol set of the ``robots all use`` line (or the only one)."""
        for robots, name in self.assignment:
            if robots is None:
                return self.protocol_sets[name]
        return next(iter(self.protocol_sets.values()))

    def protocol_for(self, robot: int) -> ProtocolSet:
        """The protocol set robot ``robot`` starts with (a named robot wins over ``all``)."""
        for robots, name in self.assignment:
            if robots is not None and robot in robots:
                return self.protocol_sets[name]
        return self.default
