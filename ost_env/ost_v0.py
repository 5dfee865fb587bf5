"""ost_v0: the Object-Sorting Task of Lin & Hsu (1996) as a PettingZoo parallel environment.

## Description
N robots search a rectangular area, partitioned equally into one subarea per robot, for M
stationary objects. Object i needs n_i robots at once to move; a group carries it at carrying
speed to its destination. Every robot runs a protocol script (default ``hcp``, the paper's
help-based cooperation protocol): rules ``(state, event, action, next_state)`` of its search,
motion and cooperation module sets, fired by sensed objects, received messages and conditions.
Physics is pymunk: robots collide with walls, each other and objects.

## Agents
``robot_0`` .. ``robot_{N-1}``, all present until the episode ends.

## Action Space
``Discrete(1)`` per robot: every module is scripted, so the only action is the no-op 0.

## Observation Space
A ``Box`` of float32 per robot, laid out by ``ost_env.observation.robot_layout`` (the table below
is generated from it; for ``hcp``):

{observation_table}
``state()`` gives the global state: every robot's observation, then per object its location,
destination, n_i / n_max and a one-hot status (at origin, carried, delivered).

## Rewards
Shared team reward: ``delivery_reward`` (1.0) per object delivered this tick minus ``tick_cost``
(0.001) per tick. The components are in ``infos[agent]["reward_components"]``.

## Starting State
Robots at the home points of their subareas; objects placed at random from the seed (n_i uniform
in 1..n_max, no overlaps), or the explicit ``objects`` scene.

## Episode End
Termination when every object is delivered; truncation at ``max_cycles`` ticks. The last step's
infos carry an ``"episode"`` record for every robot: completed, ticks, seconds, delivered,
n_objects, messages (by type), deadlocks entered / resolved / unresolved, deadlocked ticks, and
ticks spent in each state (summed over robots).

## Arguments
Every field of :class:`ost_env.config.OSTConfig` is a keyword argument (unknown keys are rejected
with the list of valid ones): n_robots, n_objects, n_max, objects, depots, allow_unsolvable,
script, max_cycles, render_mode, area_width, area_height, speed, carry_speed, sensing_radius, dt,
robot_radius, latency, wait_timeout, blocked_timeout, priority, delivery_reward, tick_cost,
record_trace. Each has a valid range (in its docstring): a value outside it, a non-finite number
or a wrong type raises ValueError naming the field and the range, before anything is built;
numpy numbers are accepted and stored as Python numbers. Sizes are bounded (n_robots <= 1024,
n_objects <= 1024, area sides <= 1000 m), and a robot moves less than its radius per physics
substep (``speed * dt / 4 < robot_radius``). With an explicit scene (``objects``) leave out
n_objects and n_max, or give the values the scene implies: a contradiction is an error.

## Calls
``reset(seed=None, options=None)``: ``seed`` is None or an int >= 0 (ValueError otherwise, a
bool included); ``options`` is None or a dict, whose keys are accepted and ignored (the env
defines no options). ``step`` before ``reset()`` or after the episode ended raises RuntimeError;
a rejected action raises before anything changes. ``close()`` releases the renderer; afterwards
``step()`` and ``render()`` raise RuntimeError until ``reset()`` reopens the env (the record and
the trace stay readable). The AEC form (``env()``, ``raw_env()``) checks each agent's action at
that agent's own step and keeps nothing of a rejected one; a done agent's step takes ``None``,
and a step once every agent is done raises RuntimeError.

## Version History
- v0: initial release.
"""

from __future__ import annotations

from typing import Any

from pettingzoo.utils.env import AECEnv

from ost_env.aec import OSTAECEnv, OSTOrderEnforcingWrapper
from ost_env.env import OSTParallelEnv
from ost_env.observation import robot_layout
from protocols.loader import load


def parallel_env(**config: Any) -> OSTParallelEnv:
    """The parallel environment; keyword arguments are :class:`OSTConfig` fields."""
    return OSTParallelEnv(**config)


def raw_env(**config: Any) -> AECEnv[str, Any, Any]:
    """The AEC form, through PettingZoo's parallel-to-AEC conversion, each action checked."""
    return OSTAECEnv(parallel_env(**config))


def env(**config: Any) -> AECEnv[str, Any, Any]:
    """The AEC form with PettingZoo's order-enforcing wrapper (a step after the end raises)."""
    return OSTOrderEnforcingWrapper(raw_env(**config))


def _card() -> str:
    states = tuple(s.name for s in load("hcp").default.states)
    return robot_layout(states).markdown()


__doc__ = (__doc__ or "").replace("{observation_table}", _card())
