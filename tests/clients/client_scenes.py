"""Small scenes that every client test drives: short episodes, so that each test crosses
episode ends (truncation at ``max_cycles``), where clients read infos and reset."""

from __future__ import annotations

import importlib
import math
import os
from types import ModuleType
from typing import Any

import numpy as np
import pytest

from ost_env import ost_v0
from ost_env.env import OSTParallelEnv


def require(module: str) -> ModuleType:
    """Import a client: skipped where it is not installed (the default venv), a failure where
    .ci/clients asks for it (``OST_REQUIRE_CLIENTS=1``)."""
    if os.environ.get("OST_REQUIRE_CLIENTS") == "1":
        return importlib.import_module(module)
    return pytest.importorskip(module)


MAX_CYCLES = 40
SMALL: dict[str, Any] = {
    "n_robots": 2,
    "n_objects": 2,
    "n_max": 2,
    "area_width": 8.0,
    "area_height": 8.0,
    "max_cycles": MAX_CYCLES,
}
# motion is learned: a Box(-1, 1, (2,)) action on every tick, no mask; in decision mode a step
# is one tick (in tick mode a tick takes two steps: one to reach the motion point, one to answer)
MOTION: dict[str, Any] = {**SMALL, "learned_modules": ("motion",), "step_mode": "decision"}
# cooperation is learned: a Discrete action with its mask in the observation
COOPERATION: dict[str, Any] = {**SMALL, "learned_modules": ("cooperation",)}


def motion_env(**overrides: Any) -> OSTParallelEnv:
    return ost_v0.parallel_env(**{**MOTION, **overrides})


def cooperation_env(**overrides: Any) -> OSTParallelEnv:
    return ost_v0.parallel_env(**{**COOPERATION, **overrides})


def motion_episode_steps() -> int:
    """The oracle for episode lengths: steps of one motion episode run directly. Nothing is
    delivered in MAX_CYCLES ticks of SMALL, so every episode is truncated at the time limit and
    has this length whatever the velocities."""
    env = motion_env()
    env.reset(seed=0)
    steps = 0
    while env.agents:
        env.step({a: np.zeros(2) for a in env.agents})
        steps += 1
    assert env.tick == MAX_CYCLES
    return steps


def is_robot_return(value: float, ticks: int) -> bool:
    """Whether ``value`` can be one robot's return over ``ticks`` ticks: the tick cost of every
    tick plus a whole number of delivery rewards (the env's own reward definition)."""
    config = ost_v0.parallel_env(**SMALL).config
    deliveries = (value + config.tick_cost * ticks) / config.delivery_reward
    return deliveries > -1e-6 and math.isclose(deliveries, round(deliveries), abs_tol=1e-5)
