"""The events this environment raises for a robot's rules (D- and C-), and the check that a
script asks for no others. R- events come from the message channel and need no check."""

from __future__ import annotations

from collections.abc import Callable, Mapping

from ost_env.modules import BY_NAME, CooperationModule, MotionModule, SearchModule
from ost_env.modules.behaviour import COMMITTED, Behaviour
from protocols.agent import Agent
from protocols.errors import ScriptError
from protocols.model import CONDITION_ORDER, Event, EventKind, Location, State
from protocols.protocol_set import ProtocolSet, Script

ConditionFn = Callable[[int, Agent], bool]
"""``holds(robot, agent)``: whether a condition is satisfied for that robot now."""

LARGE = Event(EventKind.SENSED, "large-object")
SMALL = Event(EventKind.SENSED, "small-object")
TIMERS = (Event(EventKind.CONDITION, "wait-timeout"), Event(EventKind.CONDITION, "blocked-timeout"))
CONDITIONS = tuple(Event(EventKind.CONDITION, n) for n in CONDITION_ORDER)
"""Every condition event, in the order a robot's conditions are tried within a tick."""


def condition_table(
    search: SearchModule,
    motion: MotionModule,
    cooperation: CooperationModule,
    robots: list[Agent],
    behaviour: Mapping[State, Behaviour],
    clock: Callable[[], int],
) -> dict[Event, ConditionFn]:
    """The predicate behind each condition event, reading the functional modules."""

    def group(robot: int, agent: Agent) -> bool:
        job = agent.memory.job
        return job is not None and motion.group_ready(job.object_id, robots, behaviour)

    def left_job_held(robot: int) -> bool:
        # another robot still committed to a job this robot owns, with its object not
        # delivered: the robot left that job (H18) and its reject is still on its way
        return any(
            b.robot != robot
            and b.memory.job is not None
            and b.memory.job.owner == robot
            and behaviour[b.state] in COMMITTED
            and not motion.delivered(b)
            for b in robots
        )

    def at_resume(robot: int, agent: Agent) -> bool:
        return motion.at(robot, search.resume[robot]) and not left_job_held(robot)

    coop = cooperation
    names: dict[str, ConditionFn] = {
        "subarea-searched": lambda r, a: search.finished(r),
        "at-home": lambda r, a: motion.at(r, search.home[r]),
        "at-resume-point": at_resume,
        "partners-arrived": group,
        "group-complete": group,
        "delivered": lambda r, a: motion.delivered(a),
        "approach-failed": lambda r, a: motion.approach_failed(r),
        "wait-timeout": lambda r, a: coop.elapsed(a, clock()) >= coop.wait_ticks,
        "blocked-timeout": lambda r, a: coop.elapsed(a, clock()) >= coop.blocked_ticks,
    }
    return {Event(EventKind.CONDITION, n): fn for n, fn in names.items()}


def check_script(script: Script) -> None:
    """Raise ScriptError (file:line:col) listing every state that declares no behaviour this
    environment carries out, and every sensed or condition event it cannot raise."""
    supported = {*CONDITIONS, LARGE, SMALL}
    problems: dict[str, tuple[Location | None, str]] = {}
    for ps in script.protocol_sets.values():
        for state in ps.states:
            name = ps.behaviours.get(state)
            if name is None or name not in BY_NAME:
                at = ps.state_locations.get(state.name, ps.location)
                problems.setdefault(
                    f"s{state}",
                    (
                        at,
                        f"state {state} declares no behaviour; add 'behaviour NAME for {state}' "
                        f"with NAME one of {', '.join(BY_NAME)}",
                    ),
                )
        for event in sorted(ps.events, key=str):
            if event.kind is not EventKind.RECEIVED and event not in supported:
                problems.setdefault(
                    f"e{event}",
                    (
                        _raised_at(ps, event),
                        f"{ps.name}: event {event} cannot be raised by this environment; it "
                        f"raises {', '.join(sorted(str(e) for e in supported))}",
                    ),
                )
    if problems:
        raise ScriptError(list(problems.values()))


def _raised_at(ps: ProtocolSet, event: Event) -> Location:
    """The module set line that declares it raises ``event``."""
    for ms in ps.module_sets:
        if event in ms.raises:
            return ms.location
    return ps.location
