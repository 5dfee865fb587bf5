"""What a robot does physically in an FSA state: the script declares it for each state
(``behaviour NAME for STATES``, from the documented set ``protocols.model.BEHAVIOURS``), and this
environment carries each behaviour out."""

from __future__ import annotations

import enum
from collections.abc import Mapping

from protocols.model import State
from protocols.protocol_set import Script


class Behaviour(enum.IntEnum):
    SWEEP = 0  # head for its target cell of its own subarea (the search module's goal)
    TO_JOB = 1  # go to its place around its job's object and stay there
    CARRY = 2  # go to its place, grasp, and move with the object
    TO_RESUME = 3  # go back to where its sweep stopped
    TO_HOME = 4  # go to the home point of its subarea and stay there
    STAND = 5  # stand still (awaiting an answer)


BY_NAME: dict[str, Behaviour] = {
    "sweep": Behaviour.SWEEP,
    "to-job": Behaviour.TO_JOB,
    "carry": Behaviour.CARRY,
    "to-resume": Behaviour.TO_RESUME,
    "to-home": Behaviour.TO_HOME,
    "stand": Behaviour.STAND,
}
"""The script's behaviour names (``protocols.model.BEHAVIOURS``) and what this env does."""

COMMITTED = frozenset({Behaviour.TO_JOB, Behaviour.CARRY})
"""Behaviours in which a robot is committed to its job's object."""


def behaviours_of(script: Script) -> Mapping[State, Behaviour]:
    """Each state of every protocol set of ``script`` and its declared behaviour (the script
    has been checked by ``ost_env.events.check_script``: every state has one)."""
    out: dict[State, Behaviour] = {}
    for ps in script.protocol_sets.values():
        for state, name in ps.behaviours.items():
            out[state] = BY_NAME[name]
    return out
