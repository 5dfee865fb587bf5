"""The rule engine: fires a robot's rules for the events of a tick, in a fixed order.

Order within a tick (the caller, a world, drives it; the engine keeps the order it is given):
for each robot in index order, first the messages delivered this tick in send order, then the
condition events (C-), then the sensed events (D-). The three functional modules share the one
state, so each event is looked up against the state that the previous event left.

Firing one rule: the event's effect on memory (see ``catalog``), then the action (send, command
or decision), then the transition. A decision may override the next state (only with a state
the script declares it may enter) or cancel the transition. Entering a new state re-raises the
robot's deferred messages that the new state has a rule for, oldest first, unless that rule
would only defer them again.

A message with no rule in the current state is deferred if the script says ``keep`` for it
there, else dropped. Sensed and condition events with no rule are ignored: the world raises them
again while they hold.

A decision whose module is bound to an external decider is not taken: it becomes a
:class:`PendingDecision`, the robot stops handling events (messages are deferred) until
:meth:`Engine.answer` gives the choice; the messages deferred meanwhile are then handled in
arrival order.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field

from protocols.agent import Agent, PendingDecision
from protocols.catalog import Catalog, Command
from protocols.host import Host
from protocols.messages import TO_ALL, TO_OTHERS, Job, Message
from protocols.model import ActionKind, Address, Event, EventKind, Rule, State
from protocols.strategies import STAY, Decision, DecisionContext, Outcome, PriorityKey, by_index


@dataclass(frozen=True, slots=True)
class Firing:
    """One fired rule, for traces."""

    tick: int
    robot: int
    module: str
    state: str
    event: str
    action: str
    next_state: str
    rule: str


@dataclass
class _Parked:
    pending: PendingDecision
    decision: Decision
    ctx: DecisionContext
    held: list[Message] = field(default_factory=list)  # messages that arrived meanwhile


class Engine:
    """Fires rules for agents against a host. ``record`` keeps every firing in ``firings``."""

    def __init__(
        self,
        catalog: Catalog,
        host: Host,
        priority: PriorityKey = by_index,
        record: bool = False,
    ) -> None:
        self.catalog = catalog
        self.host = host
        self.priority = priority
        self.record = record
        self.firings: list[Firing] = []
        self.external: dict[int, frozenset[str]] = {}
        self._decisions: dict[str, Decision] = {n: f() for n, f in catalog.decisions.items()}
        self._received: dict[str, Event] = {}
        self._parked: dict[int, _Parked] = {}
        self._next_decision = 0

    # -- entry points ----------------------------------------------------------------------
    def received(self, kind: str) -> Event:
        """The R- event of a message kind (cached: one dict lookup per message)."""
        event = self._received.get(kind)
        if event is None:
            event = self._received[kind] = Event(EventKind.RECEIVED, kind)
        return event

    def deliver(self, agent: Agent, messages: Iterable[Message]) -> None:
        """Handle this tick's messages for ``agent`` in send order."""
        inbox = list(messages)
        learn = self.catalog.learn
        while inbox:
            message = inbox.pop(0)
            if learn is not None:
                learn(agent, message)
            self._dispatch(agent, self.received(message.kind), message, None, inbox)

    def raise_event(self, agent: Agent, event: Event, job: Job | None = None) -> bool:
        """Handle a sensed or condition event; return whether a rule fired."""
        return self._dispatch(agent, event, None, job, [])

    def flush(self, agent: Agent) -> None:
        """Re-raise the deferred messages the agent's current state has a rule for (after its
        protocol set was switched, say)."""
        self._flush(agent, [])

    @property
    def pending(self) -> list[PendingDecision]:
        """Decision points waiting for an external decider, oldest first."""
        return [p.pending for p in self._parked.values()]

    def answer(self, agent: Agent, decision_id: int, choice: object) -> None:
        """Carry out an external choice for a pending decision; a bad choice raises ValueError
        and leaves the decision pending."""
        parked = self._parked.get(decision_id)
        if parked is None or parked.pending.robot != agent.robot:
            raise ValueError(
                f"no pending decision {decision_id} for robot {agent.robot}; "
                f"pending: {[p.id for p in self.pending]}"
            )
        options = parked.pending.options
        outcome = parked.decision.apply(parked.ctx, options, choice)
        del self._parked[decision_id]
        agent.pending = None
        self._finish(agent, parked.pending.rule, parked.pending.event, outcome, [])
        # The messages that arrived while the decision was pending now get the fate they
        # would have had (a rule, keep or drop), in arrival order, also when the decision
        # changed no state and so flushed nothing.
        inbox = [m for m in parked.held if any(d is m for d in agent.deferred)]
        agent.deferred[:] = [d for d in agent.deferred if not any(d is m for m in inbox)]
        while inbox:
            message = inbox.pop(0)
            self._dispatch(agent, self.received(message.kind), message, None, inbox)

    # -- firing ----------------------------------------------------------------------------
    def _dispatch(
        self,
        agent: Agent,
        event: Event,
        message: Message | None,
        job: Job | None,
        inbox: list[Message],
    ) -> bool:
        if agent.pending is not None:
            if message is not None:
                agent.deferred.append(message)
                self._parked[agent.pending.id].held.append(message)
            return False
        rules = agent.row.get(event)
        rule = None if rules is None else self._pick(agent, rules)
        if rule is None:
            if message is not None and event in agent.keep_here:
                agent.deferred.append(message)
            return False
        self._fire(agent, rule, event, message, job, inbox)
        return True

    def _pick(self, agent: Agent, rules: tuple[Rule, ...]) -> Rule | None:
        guards = self.catalog.guards
        for rule in rules:
            if rule.guard is None or guards[rule.guard](agent, self.host):
                return rule
        return None

    def _fire(
        self,
        agent: Agent,
        rule: Rule,
        event: Event,
        message: Message | None,
        job: Job | None,
        inbox: list[Message],
    ) -> None:
        effect = self.catalog.effects.get(event)
        if effect is not None:
            effect(agent, self.host, message, job)
        agent.last_rule = rule
        action = rule.action
        outcome: Outcome = None
        if action.kind is ActionKind.SEND:
            self._send(agent, action.name, message)
        elif action.kind is ActionKind.COMMAND:
            self.catalog.commands[action.name].run(agent, self.host, message)
        elif action.kind is ActionKind.DECIDE:
            decision = self._decisions[action.name]
            ctx = self._context(agent, event, message, job, inbox)
            options = decision.options(ctx)
            if rule.module in self.external.get(agent.robot, ()):
                self._park(agent, rule, event, message, job, decision, ctx, options)
                return
            outcome = decision.apply(ctx, options, decision.choose(ctx, options))
        self._finish(agent, rule, event, outcome, inbox)

    def _finish(
        self, agent: Agent, rule: Rule, event: Event, outcome: Outcome, inbox: list[Message]
    ) -> None:
        before = agent.state
        target: State | None = rule.next_state
        if isinstance(outcome, State):
            allowed = agent.protocol.decision_targets.get(rule.action.name, frozenset())
            if outcome not in allowed:
                raise RuntimeError(
                    f"{rule.action} chose to enter {outcome}, which the script "
                    f"does not declare it may enter ({sorted(map(str, allowed))})"
                )
            target = outcome
        elif outcome is STAY:
            target = None
        if self.record:
            self.firings.append(
                Firing(
                    self.host.tick,
                    agent.robot,
                    rule.module,
                    before.name,
                    event.label,
                    rule.action.label,
                    (target or before).name,
                    rule.label,
                )
            )
        if target is not None and target != before:
            agent.enter(target, self.host.tick)
            self._flush(agent, inbox)

    def _send(self, agent: Agent, kind: str, message: Message | None) -> None:
        address = agent.protocol.sends[kind]
        if address is Address.SENDER:
            if message is None:
                raise RuntimeError(
                    f"S-{kind} is addressed to the sender, but robot "
                    f"{agent.robot}'s rule fired on no message"
                )
            self.host.send(agent.robot, message.sender, kind, message.job)
        else:
            receiver = TO_ALL if address is Address.ALL else TO_OTHERS
            self.host.send(agent.robot, receiver, kind, agent.memory.job)

    def _context(
        self,
        agent: Agent,
        event: Event,
        message: Message | None,
        job: Job | None,
        inbox: list[Message],
    ) -> DecisionContext:
        kind = message.kind if message is not None else None
        batch = [m for m in inbox if m.kind == kind] + [
            m for m in agent.deferred if m.kind == kind and m is not message
        ]

        def consume(m: Message) -> None:
            for holder in (inbox, agent.deferred):
                for i, held in enumerate(holder):
                    if held is m:
                        del holder[i]
                        break

        def defer(m: Message) -> None:
            if not any(held is m for held in agent.deferred):
                agent.deferred.append(m)

        return DecisionContext(
            agent, self.host, event, message, job, batch, self.priority, consume, defer
        )

    def _park(
        self,
        agent: Agent,
        rule: Rule,
        event: Event,
        message: Message | None,
        job: Job | None,
        decision: Decision,
        ctx: DecisionContext,
        options: tuple[object, ...],
    ) -> None:
        pending = PendingDecision(
            id=self._next_decision,
            robot=agent.robot,
            module=rule.module,
            decision=rule.action.name,
            rule=rule,
            event=event,
            message=message,
            job=job,
            options=options,
            tick=self.host.tick,
        )
        self._next_decision += 1
        agent.pending = pending
        self._parked[pending.id] = _Parked(pending, decision, ctx)

    def _flush(self, agent: Agent, inbox: list[Message]) -> None:
        commands: Mapping[str, Command] = self.catalog.commands
        budget = 4 * len(agent.deferred) + 16  # bounds pathological scripts
        tried: set[int] = set()
        i = 0
        while i < len(agent.deferred) and agent.pending is None and budget > 0:
            message = agent.deferred[i]
            event = self.received(message.kind)
            rules = agent.row.get(event)
            if (
                message.id in tried
                or rules is None
                or all(
                    r.action.kind is ActionKind.COMMAND and commands[r.action.name].defers
                    for r in rules
                )
            ):
                i += 1
                continue
            tried.add(message.id)
            budget -= 1
            del agent.deferred[i]
            state = agent.state
            self._dispatch(agent, event, message, None, inbox)
            if agent.state != state:
                return  # entering the new state flushed what it could
            i = 0
