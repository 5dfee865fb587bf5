"""The parse tree of a script, before any name is resolved: what the text says, with locations."""

from __future__ import annotations

from dataclasses import dataclass, field

from protocols.model import Location


@dataclass(frozen=True)
class StateExpr:
    """A state expression as written: one name, a set, or a complement of either."""

    names: tuple[str, ...]
    complement: bool
    braces: bool
    location: Location

    def __str__(self) -> str:
        body = "{" + ", ".join(self.names) + "}" if self.braces else self.names[0]
        return "~" + body if self.complement else body


@dataclass(frozen=True)
class RuleSyntax:
    label: str | None
    state: StateExpr
    event: str
    event_location: Location
    action: str
    action_location: Location
    target: str | None  # None for "-"
    target_location: Location
    guard: str | None
    location: Location


@dataclass(frozen=True)
class ModuleSetSyntax:
    name: str
    module: str
    raises: tuple[tuple[str, Location], ...]
    rules: tuple[RuleSyntax, ...]
    location: Location


@dataclass(frozen=True)
class FateSyntax:
    event: str
    keep: bool
    where: StateExpr | None
    location: Location


@dataclass
class ScriptSyntax:
    """Everything one script file declares, in the order written."""

    file: str
    includes: list[tuple[str, Location]] = field(default_factory=list)
    name: str | None = None
    title: str | None = None
    states: list[tuple[str, Location]] = field(default_factory=list)
    initial: tuple[str, Location] | None = None
    terminal: list[tuple[str, Location]] = field(default_factory=list)
    sets: list[tuple[str, tuple[str, ...], Location]] = field(default_factory=list)
    sends: list[tuple[str, str, Location]] = field(default_factory=list)
    decisions: list[tuple[str, tuple[str, ...], Location]] = field(default_factory=list)
    # what a decision (M-d), a command or an event's effect (R-m) may send, as written:
    # (what: "decision" | "command" | "effect", its name, the message kinds, where)
    emits: list[tuple[str, str, tuple[str, ...], Location]] = field(default_factory=list)
    # a world behaviour and the states that have it
    behaviours: list[tuple[str, tuple[tuple[str, Location], ...], Location]] = field(
        default_factory=list
    )
    fates: list[FateSyntax] = field(default_factory=list)
    modulesets: list[ModuleSetSyntax] = field(default_factory=list)
    protocols: list[tuple[str, tuple[tuple[str, Location], ...], Location]] = field(
        default_factory=list
    )
    robots: list[tuple[tuple[int, ...] | None, str, Location]] = field(default_factory=list)
