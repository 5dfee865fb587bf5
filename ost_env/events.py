"""The events this environment raises for a robot's rules (D- and C-), and the check that a
script asks for no others. R- events come from the message channel and need no check."""

from __future__ import annotations

from collections.abc import Callable

from ost_env.modules import BEHAVIOURS, CooperationModule, MotionModule, SearchModule
from ost_env.modules.behaviour import Behaviour
from protocols.agent import Agent
from protocols.model import Event, EventKind, State
from protocols.protocol_set import Script

ConditionFn = Callable[[int, Agent], bool]
"""``holds(robot, agent)``: whether a condition is satisfied for that robot now."""

LARGE = Event(EventKind.SENSED, "large-object")
SMALL = Event(EventKind.SENSED, "small-object")
TIMERS = (Event(EventKind.CONDITION, "wait-timeout"), Event(EventKind.CONDITION, "blocked-timeout"))
CONDITIONS = tuple(
    Event(EventKind.CONDITION, n)
    for n in (
        "subarea-searched",
        "at-home",
        "at-resume-point",
        "partners-arrived",
        "group-complete",
        "delivered",
        "approach-failed",
        "wait-timeout",
        "blocked-timeout",
    )
)
"""Every condition event, in the order a robot's conditions are tried within a tick."""


def condition_table(
    search: SearchModule,
    motion: MotionModule,
    cooperation: CooperationModule,
    robots: list[Agent],
    behaviour: dict[State, Behaviour],
    clock: Callable[[], int],
) -> dict[Event, ConditionFn]:
    """The predicate behind each condition event, reading the functional modules."""

    def group(robot: int, agent: Agent) -> bool:
        job = agent.memory.job
        return job is not None and motion.group_ready(job.object_id, robots, behaviour)

    coop = cooperation
    names: dict[str, ConditionFn] = {
        "subarea-searched": lambda r, a: search.finished(r),
        "at-home": lambda r, a: motion.at(r, search.home[r]),
        "at-resume-point": lambda r, a: motion.at(r, search.resume[r]),
        "partners-arrived": group,
        "group-complete": group,
        "delivered": lambda r, a: motion.delivered(a),
        "approach-failed": lambda r, a: motion.approach_failed(r),
        "wait-timeout": lambda r, a: coop.elapsed(a, clock()) >= coop.wait_ticks,
        "blocked-timeout": lambda r, a: coop.elapsed(a, clock()) >= coop.blocked_ticks,
    }
    return {Event(EventKind.CONDITION, n): fn for n, fn in names.items()}


def check_script(script: Script) -> None:
    """Raise ValueError if the script uses a state with no behaviour here, or declares a
    sensed or condition event this environment cannot raise."""
    supported = {*CONDITIONS, LARGE, SMALL}
    for ps in script.protocol_sets.values():
        unknown_states = [s.name for s in ps.states if s.name not in BEHAVIOURS]
        if unknown_states:
            raise ValueError(
                f"script {script.name!r} uses states {unknown_states} that this "
                f"environment has no behaviour for; known: "
                f"{', '.join(BEHAVIOURS)}"
            )
        for event in ps.events:
            if event.kind is not EventKind.RECEIVED and event not in supported:
                raise ValueError(
                    f"script {script.name!r} declares event {event}, which this "
                    f"environment cannot raise; it raises "
                    f"{', '.join(sorted(str(e) for e in supported))}"
                )
