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

Every decision asks the decider bound to the rule's (robot, module) (see
:mod:`protocols.decisions`). The ``*_steps`` entry points are generators: a decision bound to
:data:`~protocols.decisions.LEARNED` is yielded as a :class:`DecisionPoint`, and the generator
resumes, exactly where it stopped, with the choice sent back (``gen.send(choice)``). Nothing else
happens in between, so a learned decider that answers with ``point.scripted`` reproduces the
scripted run exactly. ``deliver`` and ``raise_event`` run the same generators for callers whose
bindings are all in-process.
"""

from __future__ import annotations

from collections.abc import Generator, Iterable, Mapping
from dataclasses import dataclass

from protocols.agent import Agent
from protocols.catalog import Catalog, Command
from protocols.decisions import LEARNED, SCRIPTED, Binding, DecisionPoint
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
    reentered: bool = False
    """The rule named its own state as the next one: the robot re-entered it (its time in
    state restarts, as on any entry); a rule with next state ``-`` stays without re-entering."""


Steps = Generator[DecisionPoint, object, bool]
"""A step generator: yields learned decision points, receives their choices, returns whether a
rule fired."""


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
        self.bindings: dict[tuple[int, str], Binding] = {}
        self._decisions: dict[str, Decision] = {n: f() for n, f in catalog.decisions.items()}
        self._received: dict[str, Event] = {}

    # -- entry points ----------------------------------------------------------------------
    def received(self, kind: str) -> Event:
        """The R- event of a message kind (cached: one dict lookup per message)."""
        event = self._received.get(kind)
        if event is None:
            event = self._received[kind] = Event(EventKind.RECEIVED, kind)
        return event

    def binding(self, robot: int, module: str) -> Binding:
        return self.bindings.get((robot, module), SCRIPTED)

    def deliver_steps(self, agent: Agent, messages: Iterable[Message]) -> Steps:
        """Handle this tick's messages for ``agent`` in send order."""
        inbox = list(messages)
        learn = self.catalog.learn
        while inbox:
            message = inbox.pop(0)
            if learn is not None:
                learn(agent, message)
            yield from self._dispatch(agent, self.received(message.kind), message, None, inbox)
        return True

    def raise_steps(self, agent: Agent, event: Event, job: Job | None = None) -> Steps:
        """Handle a sensed or condition event; return whether a rule fired."""
        return (yield from self._dispatch(agent, event, None, job, []))

    def flush_steps(self, agent: Agent) -> Steps:
        """Re-raise the deferred messages the agent's current state has a rule for (after its
        protocol set was switched, say)."""
        yield from self._flush(agent, [])
        return True

    def deliver(self, agent: Agent, messages: Iterable[Message]) -> None:
        """:meth:`deliver_steps` for robots whose deciders are all in-process."""
        _run(self.deliver_steps(agent, messages))

    def raise_event(self, agent: Agent, event: Event, job: Job | None = None) -> bool:
        """:meth:`raise_steps` for robots whose deciders are all in-process."""
        return _run(self.raise_steps(agent, event, job))

    def flush(self, agent: Agent) -> None:
        _run(self.flush_steps(agent))

    # -- firing ----------------------------------------------------------------------------
    def _dispatch(
        self,
        agent: Agent,
        event: Event,
        message: Message | None,
        job: Job | None,
        inbox: list[Message],
    ) -> Steps:
        rules = agent.row.get(event)
        rule = None if rules is None else self._pick(agent, rules)
        if rule is None:
            if message is not None and event in agent.keep_here:
                agent.deferred.append(message)
            return False
        yield from self._fire(agent, rule, event, message, job, inbox)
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
    ) -> Steps:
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
            scripted = decision.choose(ctx, options)
            binding = self.bindings.get((agent.robot, rule.module), SCRIPTED)
            if binding is SCRIPTED:
                choice = scripted
            else:
                point = DecisionPoint(
                    robot=agent.robot,
                    module=rule.module,
                    kind=action.name,
                    tick=self.host.tick,
                    options=decision.describe(ctx, options),
                    scripted=scripted,
                    shape=decision.shape,
                    needed=decision.needed(ctx),
                )
                if binding is LEARNED:
                    agent.pending = point
                    try:
                        choice = yield point
                    finally:
                        agent.pending = None
                else:
                    choice = binding.decide(point)  # type: ignore[union-attr]
                    point.check(choice)
            outcome = decision.apply(ctx, options, choice)
        yield from self._finish(agent, rule, event, outcome, inbox)
        return True

    def _finish(
        self, agent: Agent, rule: Rule, event: Event, outcome: Outcome, inbox: list[Message]
    ) -> Steps:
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
                    target == before,
                )
            )
        if target is not None:
            agent.enter(target, self.host.tick)
            yield from self._flush(agent, inbox)
        return True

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

        learn = self.catalog.learn

        def consume(m: Message) -> None:
            for holder in (inbox, agent.deferred):
                for i, held in enumerate(holder):
                    if held is m:
                        del holder[i]
                        if holder is inbox and learn is not None:
                            learn(agent, m)  # handled now: delivered like any other
                        break

        def defer(m: Message) -> None:
            if not any(held is m for held in agent.deferred):
                agent.deferred.append(m)

        return DecisionContext(
            agent, self.host, event, message, job, batch, self.priority, consume, defer
        )

    def _flush(self, agent: Agent, inbox: list[Message]) -> Steps:
        commands: Mapping[str, Command] = self.catalog.commands
        budget = 4 * len(agent.deferred) + 16  # bounds pathological scripts
        tried: set[int] = set()
        i = 0
        while i < len(agent.deferred) and budget > 0:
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
            yield from self._dispatch(agent, event, message, None, inbox)
            if agent.state != state:
                return True  # entering the new state flushed what it could
            i = 0
        return True


def _run(steps: Steps) -> bool:
    """Drive a step generator whose decisions are all in-process."""
    try:
        point = next(steps)
    except StopIteration as done:
        return bool(done.value)
    steps.close()
    raise RuntimeError(
        f"robot {point.robot}'s {point.module} module is bound to a learned decider; "
        f"drive the engine with its *_steps generators and send the choices back"
    )
