"""The protocol manager: loads protocol sets into robots and changes them at run time.

It is the supervisor's handle on the robots (a person, a test, or another agent): add and delete
protocol sets, activate (switch) one per robot, and bind each functional module of a robot to the
decider that takes its decisions: the script's strategies (``"scripted"``), an in-process
:class:`~protocols.decisions.Decider`, or ``"learned"``, whose decision points leave the engine's
step generators to be answered from outside (the environment's actions). That slot is where
learned policies replace single modules.
"""

from __future__ import annotations

from collections.abc import Iterable

from protocols.agent import Agent
from protocols.catalog import Catalog, default_catalog
from protocols.decisions import LEARNED, SCRIPTED, Binding, Decider
from protocols.engine import Engine
from protocols.host import Host
from protocols.protocol_set import ProtocolSet, Script
from protocols.strategies import PRIORITY_RULES

BINDINGS = ("scripted", "learned")


class ProtocolManager:
    """Owns the agents of ``n_robots`` robots and the engine that fires their rules."""

    def __init__(
        self,
        script: Script,
        n_robots: int,
        host: Host,
        catalog: Catalog | None = None,
        priority: str = "index",
        record: bool = False,
    ) -> None:
        if isinstance(n_robots, bool) or not isinstance(n_robots, int) or n_robots < 1:
            raise ValueError(f"n_robots must be a positive int, got {n_robots!r}")
        if priority not in PRIORITY_RULES:
            raise ValueError(
                f"unknown priority rule {priority!r}; valid: {', '.join(PRIORITY_RULES)}"
            )
        named = {r for robots, _ in script.assignment if robots for r in robots}
        if named and max(named) >= n_robots:
            raise ValueError(
                f"script {script.name!r} assigns protocol sets to robots "
                f"{sorted(r for r in named if r >= n_robots)}, but there are only "
                f"{n_robots} robots (0..{n_robots - 1})"
            )
        self.script = script
        self.host = host
        self.library: dict[str, ProtocolSet] = dict(script.protocol_sets)
        self.engine = Engine(catalog or default_catalog(), host, PRIORITY_RULES[priority], record)
        self.agents = [Agent(r, script.protocol_for(r), host.tick) for r in range(n_robots)]

    # -- the protocol library ----------------------------------------------------------------
    def add(self, protocol: ProtocolSet) -> None:
        """Make a protocol set available for activation (replacing none)."""
        if protocol.name in self.library:
            raise ValueError(f"a protocol set named {protocol.name!r} is already loaded")
        self.library[protocol.name] = protocol

    def delete(self, name: str) -> None:
        """Remove a protocol set that no robot is running."""
        self._get(name)
        users = [a.robot for a in self.agents if a.protocol.name == name]
        if users:
            raise ValueError(
                f"protocol set {name!r} is active on robots {users}; switch them first"
            )
        del self.library[name]

    def activate(self, name: str, robots: Iterable[int] | None = None) -> None:
        """Switch the given robots (default: all) to protocol set ``name`` now."""
        protocol = self._get(name)
        chosen = self._robots(robots)
        for robot in chosen:
            agent = self.agents[robot]
            if agent.pending is not None:
                raise ValueError(f"robot {robot} has a pending decision; answer it first")
        for robot in chosen:
            self.agents[robot].switch(protocol, self.host.tick)
            self.engine.flush(self.agents[robot])

    # -- module slots ----------------------------------------------------------------------
    def bind(self, robot: int, module: str, decider: str | Decider) -> None:
        """Bind ``robot``'s functional ``module`` to ``"scripted"``, ``"learned"`` or an
        in-process :class:`~protocols.decisions.Decider`."""
        (agent,) = (self.agents[r] for r in self._robots([robot]))
        if module not in agent.protocol.modules:
            raise ValueError(
                f"unknown module {module!r}; robot {robot} runs "
                f"{agent.protocol.name!r} with modules {agent.protocol.modules}"
            )
        binding: Binding
        if isinstance(decider, str):
            if decider not in BINDINGS:
                raise ValueError(f"decider must be one of {BINDINGS} or a Decider, got {decider!r}")
            binding = SCRIPTED if decider == "scripted" else LEARNED
        elif callable(getattr(decider, "decide", None)):
            binding = decider
        else:
            raise ValueError(f"decider must be one of {BINDINGS} or a Decider, got {decider!r}")
        if agent.pending is not None:
            raise ValueError(f"robot {robot} has a pending decision; answer it first")
        if binding is SCRIPTED:
            self.engine.bindings.pop((robot, module), None)
        else:
            self.engine.bindings[(robot, module)] = binding

    def binding(self, robot: int, module: str) -> str | Decider:
        found = self.engine.binding(robot, module)
        if found is SCRIPTED:
            return "scripted"
        if found is LEARNED:
            return "learned"
        return found  # type: ignore[return-value]

    # -- helpers -----------------------------------------------------------------------------
    def _get(self, name: str) -> ProtocolSet:
        if name not in self.library:
            raise ValueError(f"unknown protocol set {name!r}; loaded: {', '.join(self.library)}")
        return self.library[name]

    def _robots(self, robots: Iterable[int] | None) -> list[int]:
        if robots is None:
            return list(range(len(self.agents)))
        chosen = list(robots)
        bad = [r for r in chosen if not isinstance(r, int) or not 0 <= r < len(self.agents)]
        if bad:
            raise ValueError(f"unknown robots {bad}; valid: 0..{len(self.agents) - 1}")
        return chosen
