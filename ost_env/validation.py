"""Validation of the action dict of a step: every problem raises before anything changes."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
from gymnasium import spaces


def check_agents(agents: Sequence[str], actions: Mapping[str, Any]) -> None:
    """Raise ValueError unless ``actions`` names exactly the live agents."""
    unknown = sorted(set(actions) - set(agents), key=repr)
    if unknown:
        raise ValueError(f"unknown agents {unknown}; agents are {list(agents)}")
    missing = sorted(set(agents) - set(actions))
    if missing:
        raise ValueError(f"actions missing for agents {missing}; every agent must act")


def check_actions(
    agents: Sequence[str], action_spaces: Mapping[str, spaces.Space[Any]], actions: object
) -> None:
    """Raise TypeError or ValueError naming the agent, the action and what is valid."""
    if not isinstance(actions, Mapping):
        raise TypeError(f"actions must be a dict agent -> action, got {type(actions)}")
    if len(actions) == len(agents) and all(
        type(actions.get(a, None)) is int and actions[a] == 0 for a in agents
    ):
        return  # the common case, checked without building sets or numpy scalars
    check_agents(agents, actions)
    for name, action in actions.items():
        space = action_spaces[name]
        ok = isinstance(action, int | np.integer) and not isinstance(action, bool | np.bool_)
        if isinstance(action, np.ndarray) and action.shape == () and action.dtype.kind in "iu":
            ok, action = True, int(action)
        if isinstance(action, float | np.floating) and math.isnan(action):
            raise ValueError(f"action of {name} is NaN; valid: {space}")
        if not ok or not -(2**63) <= action < 2**63 or not space.contains(np.int64(action)):
            raise ValueError(
                f"action of {name} is {action!r}, not in {space} "
                f"(every module is scripted: the only action is 0)"
            )
