"""The last delivery's state change, inside the episode's last tick.

A delivery happens in a tick's physics, and the robots that carried the object notice it
(``C-delivered``: release, then RETURNING or I-RETURNING in the shipped scripts) in the next
tick's modules phase. After the last delivery there is no next tick: the episode ended with
those robots still CARRYING an object the record counts as delivered, and the last GIF frame
showed them so. :func:`release_on_completion` fires that condition at the end of the tick that
completed the episode, robot by robot in index order, as the modules phase would have.
"""

from __future__ import annotations

from collections.abc import Generator
from typing import TYPE_CHECKING

from ost_env.decision_channel import Batch
from protocols.model import Event, EventKind

if TYPE_CHECKING:
    from ost_env.env import OSTParallelEnv

DELIVERED_EVENT = Event(EventKind.CONDITION, "delivered")


def release_on_completion(env: OSTParallelEnv) -> Generator[Batch, dict[int, object], None]:
    """Fire ``C-delivered`` for every robot whose state has a rule on it and for which it holds.

    Only that condition: the others (arrivals, timeouts) describe the world's next tick, which
    does not come. A learned decision its rule raises is handed out like any other (the step
    that completes the episode then ends only once it is answered)."""
    engine = env.manager.engine
    for robot, agent in enumerate(env.robots):
        holds = next((fn for e, fn in env._conditions_of(agent) if e == DELIVERED_EVENT), None)
        if holds is None or not holds(robot, agent):
            continue
        state = agent.state
        yield from env._decide(engine.raise_steps(agent, DELIVERED_EVENT))
        if agent.state != state:
            env.motion.state_changed()
