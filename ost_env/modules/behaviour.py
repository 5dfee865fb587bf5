"""What a robot does physically in each FSA state of the OST scripts."""

from __future__ import annotations

import enum


class Behaviour(enum.IntEnum):
    SWEEP = 0  # head for its target cell of its own subarea (the search module's goal)
    TO_JOB = 1  # go to its place around its job's object and stay there
    CARRY = 2  # go to its place, grasp, and move with the object
    TO_RESUME = 3  # go back to where its sweep stopped
    TO_HOME = 4  # go to the home point of its subarea and stay there
    STAND = 5  # stand still (awaiting an answer)


BEHAVIOURS: dict[str, Behaviour] = {
    "SEARCHING": Behaviour.SWEEP,
    "WAITING": Behaviour.TO_JOB,
    "BLOCKED": Behaviour.TO_JOB,
    "HELPING": Behaviour.TO_JOB,
    "CARRYING": Behaviour.CARRY,
    "RETURNING": Behaviour.TO_RESUME,
    "I-RETURNING": Behaviour.TO_HOME,
    "SUB-FIN": Behaviour.TO_HOME,
    "IDLE": Behaviour.TO_HOME,
    "S-REPLY": Behaviour.STAND,
    "R-REPLY": Behaviour.STAND,
    "I-REPLY": Behaviour.STAND,
}
"""The states a script run by this environment may use, and their behaviour."""

COMMITTED = frozenset({Behaviour.TO_JOB, Behaviour.CARRY})
"""Behaviours in which a robot is committed to its job's object."""
