"""The protocol manager: loads protocol sets into robots and changes them at run time.

It is the supervisor's handle on the robots (a person, a test, or another agent): add and delete
protocol sets, activate (switch) one per robot, and bind each functional module of a robot either
to its scripted module set or to an external decider, whose decisions stay pending until the
caller answers them. That slot is where learned policies replace single modules.
"""

from __future__ import annotations

from collections.abc import Iterable

from protocols.agent import Agent, PendingDecision
from protocols.catalog import Catalog, default_catalog
from protocols.engine import Engine
from protocols.host import Host
from protocols.protocol_set import ProtocolSet, Script
from protocols.strategies import PRIORITY_RULES

SCRIPTED = "scripted"
EXTERNAL = "external"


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
    def bind(self, robot: int, module: str, decider: str) -> None:
        """Bind ``robot``'s functional ``module`` to ``"scripted"`` or ``"external"``."""
        (agent,) = (self.agents[r] for r in self._robots([robot]))
        if module not in agent.protocol.modules:
            raise ValueError(
                f"unknown module {module!r}; robot {robot} runs "
                f"{agent.protocol.name!r} with modules {agent.protocol.modules}"
            )
        if decider not in (SCRIPTED, EXTERNAL):
            raise ValueError(f"decider must be {SCRIPTED!r} or {EXTERNAL!r}, got {decider!r}")
        current = set(self.engine.external.get(robot, frozenset()))
        if decider == EXTERNAL:
            current.add(module)
        else:
            current.discard(module)
        self.engine.external[robot] = frozenset(current)

    def binding(self, robot: int, module: str) -> str:
        return EXTERNAL if module in self.engine.external.get(robot, ()) else SCRIPTED

    @property
    def pending(self) -> list[PendingDecision]:
        return self.engine.pending

    def answer(self, decision_id: int, choice: object) -> None:
        """Answer a pending decision with an index (or tuple of indices) into its options."""
        for p in self.engine.pending:
            if p.id == decision_id:
                self.engine.answer(self.agents[p.robot], decision_id, choice)
                return
        raise ValueError(
            f"no pending decision {decision_id}; pending: {[p.id for p in self.engine.pending]}"
        )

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
