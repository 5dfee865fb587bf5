"""The implementations a script's names are bound to: commands, decisions, guards, and what
firing a rule on an event, or receiving a message, means for a robot's memory.

``default_catalog()`` binds the names the Object-Sorting Task scripts use. Names are looked up
once, when the engine is built; the engine then calls these objects directly.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field

from protocols.agent import Agent
from protocols.builder import Implementations
from protocols.host import Host
from protocols.messages import Job, Message
from protocols.model import Event, EventKind
from protocols.strategies import DECISIONS, Decision

CommandFn = Callable[[Agent, Host, Message | None], None]
GuardFn = Callable[[Agent, Host], bool]
EffectFn = Callable[[Agent, Host, Message | None, Job | None], None]
LearnFn = Callable[[Agent, Message], None]


@dataclass(frozen=True)
class Command:
    """A physical or internal command. ``defers``: it keeps the trigger message for later, so
    a deferred message is never re-raised into a state whose rule would only defer it again."""

    run: CommandFn
    defers: bool = False
    sends: frozenset[str] = frozenset()  # the message kinds it may send


@dataclass(frozen=True)
class Catalog:
    commands: Mapping[str, Command]
    decisions: Mapping[str, Callable[[], Decision]]
    guards: Mapping[str, GuardFn]
    effects: Mapping[Event, EffectFn] = field(default_factory=dict)
    learn: LearnFn | None = None
    effect_sends: Mapping[Event, frozenset[str]] = field(default_factory=dict)

    def implementations(self) -> Implementations:
        # A decision's class states, as ``may_enter``, which states it can enter of its own.
        states = {n: getattr(f, "may_enter", None) for n, f in self.decisions.items()}
        emits: dict[tuple[str, str], frozenset[str]] = {}
        for name, factory in self.decisions.items():
            emits[("decision", f"M-{name}")] = frozenset(getattr(factory, "sends", ()))
        for name, command in self.commands.items():
            emits[("command", name)] = command.sends
        for event, kinds in self.effect_sends.items():
            emits[("effect", event.label)] = kinds
        return Implementations(
            emits={k: v for k, v in emits.items() if v},
            commands=frozenset(self.commands),
            decisions=frozenset(self.decisions),
            guards=frozenset(self.guards),
            decision_states={n: frozenset(s) for n, s in states.items() if s is not None},
        )


# -- commands -------------------------------------------------------------------------------
def _grasp(agent: Agent, host: Host, message: Message | None) -> None:
    if agent.memory.job is None:
        raise RuntimeError(f"robot {agent.robot}: grasp with no job in memory")
    host.grasp(agent.robot, agent.memory.job)


def _release(agent: Agent, host: Host, message: Message | None) -> None:
    host.release(agent.robot)
    memory = agent.memory
    memory.job, memory.slot, memory.offered = None, 0, None
    memory.partners.clear()


def _withdraw(agent: Agent, host: Host, message: Message | None) -> None:
    """A helper that cannot reach a place at the object tells the job's owner and drops the job
    (ours: the scripts' C-approach-failed rules)."""
    memory = agent.memory
    job = memory.job
    if job is not None and job.owner != agent.robot:
        host.send(agent.robot, job.owner, "withdraw", job)
    memory.job, memory.slot, memory.offered = None, 0, None
    memory.partners.clear()


def _enqueue(agent: Agent, host: Host, message: Message | None) -> None:
    if message is not None:
        agent.deferred.append(message)


# -- effects of firing a rule on an event ----------------------------------------------------
def _withdrawn(agent: Agent, host: Host, message: Message | None, job: Job | None) -> None:
    """A withdraw from a partner of the robot's own job frees that partner's place in the group,
    so the owner's next M-select-partner accepts a new helper for it."""
    memory = agent.memory
    own = memory.job
    if (
        message is not None
        and message.job is not None
        and own is not None
        and own.owner == agent.robot
        and message.job.object_id == own.object_id
        and message.sender in memory.partners
    ):
        memory.partners.remove(message.sender)


def _adopt_found(agent: Agent, host: Host, message: Message | None, job: Job | None) -> None:
    """A sensed object that fires a rule becomes the robot's own job."""
    memory = agent.memory
    memory.job, memory.slot = job, 0
    memory.partners.clear()


def _adopt_accepted(agent: Agent, host: Host, message: Message | None, job: Job | None) -> None:
    """An accept makes its job the robot's job; a robot leaving its own job (deadlock
    resolution) withdraws from it by rejecting the partners it had accepted."""
    memory = agent.memory
    if message is None or message.job is None:
        return
    own = memory.job
    if own is not None and own.owner == agent.robot:
        for partner in memory.partners:
            host.send(agent.robot, partner, "reject", own)
    memory.partners.clear()
    memory.job, memory.slot, memory.offered = message.job, message.slot, None


def _answered(agent: Agent, host: Host, message: Message | None, job: Job | None) -> None:
    """A reject ends an offer; from the owner of the job being helped, it withdraws the job."""
    memory = agent.memory
    memory.offered = None
    helped = memory.job
    if (
        message is not None
        and helped is not None
        and helped.owner != agent.robot
        and message.sender == helped.owner
    ):
        memory.job, memory.slot = None, 0


def _learn(agent: Agent, message: Message) -> None:
    """Every delivered message tells the receiver whether its sender is blocked."""
    if message.kind in ("isblocked", "blocked"):
        agent.memory.blocked_peers[message.sender] = message.job
    else:
        agent.memory.blocked_peers.pop(message.sender, None)


WAITING_GUARD = "not-waiting-at-job"
"""The guard that reads a world fact beyond the robot's own state: whether it stands at its
job's object waiting for its group (:meth:`protocols.host.Host.waiting_at_job`)."""
AT_JOB_GUARD = "waiting-at-job"
"""The same fact, the other way round: the robot stands at its job's object waiting for its
group."""
GROUP_GUARDS = frozenset({WAITING_GUARD, AT_JOB_GUARD})
"""The guards that read :meth:`protocols.host.Host.waiting_at_job`."""


def _offer_out(agent: Agent, host: Host) -> bool:
    """The robot has replied to a request (or a blocked robot) and awaits the answer: an
    accept or a reject will come (``memory.offered``)."""
    return agent.memory.offered is not None


def default_catalog() -> Catalog:
    """The bindings of the Object-Sorting Task scripts."""
    return Catalog(
        commands={
            "pick up": Command(_grasp),
            "grasp": Command(_grasp),
            "release": Command(_release),
            "enqueue help": Command(_enqueue, defers=True),
            "withdraw": Command(_withdraw, sends=frozenset({"withdraw"})),
        },
        decisions=dict(DECISIONS),
        guards={
            "subarea-unfinished": lambda agent, host: host.subarea_unfinished(agent.robot),
            WAITING_GUARD: lambda agent, host: not host.waiting_at_job(agent.robot),
            AT_JOB_GUARD: lambda agent, host: host.waiting_at_job(agent.robot),
            "offer-out": _offer_out,
            "no-offer-out": lambda agent, host: not _offer_out(agent, host),
        },
        effects={
            Event(EventKind.SENSED, "large-object"): _adopt_found,
            Event(EventKind.SENSED, "small-object"): _adopt_found,
            Event(EventKind.RECEIVED, "accept"): _adopt_accepted,
            Event(EventKind.RECEIVED, "reject"): _answered,
            Event(EventKind.RECEIVED, "withdraw"): _withdrawn,
        },
        learn=_learn,
        effect_sends={Event(EventKind.RECEIVED, "accept"): frozenset({"reject"})},
    )
