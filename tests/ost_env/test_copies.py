"""Copies of an env (pickle, cloudpickle, deepcopy) at any point are independent envs that go
on exactly as the original does: after reset, steps, an ``rgb_array`` render, ``close()``, mid-
decision, unseeded, on the AEC form; run in either order, neither moves the other."""

from __future__ import annotations

import copy
import dataclasses
import enum
import gc
import pickle
import types

import cloudpickle
import numpy as np
import pytest
from learned import random_policy, scripted_policy

from ost_env import ost_v0
from protocols.decisions import LEARNED, SCRIPTED

COPIERS = {
    "deepcopy": copy.deepcopy,
    "pickle": lambda env: pickle.loads(pickle.dumps(env)),
    "cloudpickle": lambda env: cloudpickle.loads(cloudpickle.dumps(env)),
}


def advance(env, ticks, policy=scripted_policy):
    """Step until ``ticks`` more ticks have run (or the episode ends); the positions after
    every step."""
    out = []
    goal = env.tick + ticks
    while env.agents and env.tick < goal:
        env.step(policy(env))
        out.append(env.world.robot_positions.tobytes() + env.world.object_positions.tobytes())
    return out


def clocks(env):
    """The env's tick and the one its protocol reads (the services' clock): a copy whose clock
    still read the original's tick would show here."""
    return env.tick, env.services.tick


SCENES = {
    "fresh": ({}, 0, False),
    "rendered": ({}, 250, True),
    "paused": ({"learned_modules": ("cooperation",)}, 120, False),  # may be paused mid-tick
    "motion": ({"learned_modules": ("motion",), "n_robots": 3, "n_objects": 4}, 60, False),
}
QUICK = {
    ("deepcopy", "rendered", "copy first"),
    ("deepcopy", "paused", "original first"),
    ("pickle", "paused", "copy first"),
    ("pickle", "motion", "original first"),
    ("cloudpickle", "rendered", "original first"),
    ("cloudpickle", "fresh", "copy first"),
}
"""Every copier, scene and order once in the default run; the whole matrix with -m slow."""
CASES = [
    pytest.param(how, scene, order, marks=() if (how, scene, order) in QUICK else pytest.mark.slow)
    for how in COPIERS
    for scene in SCENES
    for order in ("copy first", "original first")
]


@pytest.mark.parametrize("how,scene,order", CASES)
def test_a_copy_goes_on_exactly_as_the_original(how, scene, order):
    config, warmup, render = SCENES[scene]
    env = ost_v0.parallel_env(**config, render_mode="rgb_array" if render else None)
    env.reset(seed=5)
    # random answers (not the script's): the copy must replay the answers actually given
    advance(env, warmup, random_policy(np.random.default_rng(11)))
    if render:
        env.render()
    twin = COPIERS[how](env)
    assert twin is not env and twin.world is not env.world
    assert (twin.tick, twin.pending().keys()) == (env.tick, env.pending().keys())
    first, second = (twin, env) if order == "copy first" else (env, twin)
    before = clocks(second)
    ran = advance(first, 1000, random_policy(np.random.default_rng(3)))
    assert clocks(second) == before, "the other env moved (or its clock did)"
    assert len(ran) > 0
    assert advance(second, 1000, random_policy(np.random.default_rng(3))) == ran
    assert clocks(twin) == clocks(env)
    if render:
        assert np.array_equal(twin.render(), env.render())


def test_an_unseeded_episode_copies_too():
    """reset() with no seed draws one and keeps it: a copy replays the same episode."""
    env = ost_v0.parallel_env()
    env.reset()
    advance(env, 40)
    twin = pickle.loads(pickle.dumps(env))
    assert twin.scene() == env.scene()
    assert advance(twin, 1000) == advance(env, 1000)
    other = ost_v0.parallel_env()
    other.reset(seed=env.seed_used)  # the kept seed replays the episode from its start
    assert other.scene() == env.scene()


@pytest.mark.parametrize("how", list(COPIERS))
def test_a_copy_resets_to_the_originals_next_episode(how):
    """The stream of episode seeds is copied too: the next unseeded reset of a copy plays the
    episode the original's next unseeded reset plays."""
    env = ost_v0.parallel_env(n_robots=2, n_objects=3, n_max=2)
    env.reset(seed=3)
    env.reset()
    advance(env, 20)
    twin = COPIERS[how](env)
    twin.reset()
    env.reset()
    assert twin.seed_used == env.seed_used
    assert twin.scene() == env.scene()
    twin.reset()
    env.reset()
    assert twin.scene() == env.scene()


@pytest.mark.parametrize("how", list(COPIERS))
def test_a_copy_after_close_is_closed_and_reopens(how):
    env = ost_v0.parallel_env(render_mode="rgb_array", n_robots=2, n_objects=3, n_max=2)
    env.reset(seed=4)
    advance(env, 30)
    env.render()
    env.close()
    twin = COPIERS[how](env)
    assert twin.closed and twin.tick == env.tick == 30
    with pytest.raises(RuntimeError, match="closed"):
        twin.step({a: 0 for a in twin.agents})
    with pytest.raises(RuntimeError, match="closed"):
        twin.render()
    twin.reset(seed=9)
    assert not twin.closed and env.closed  # reopening the copy leaves the original closed
    env.reset(seed=9)
    assert advance(twin, 300) == advance(env, 300)
    assert np.array_equal(twin.render(), env.render())


@pytest.mark.parametrize("how", list(COPIERS))
def test_an_aec_env_copies_mid_cycle(how):
    env = ost_v0.env(n_robots=3, n_objects=4)
    env.reset(seed=2)
    for _ in range(3 * 40 + 1):  # 40 cycles and one agent into the next
        env.step(0)
    twin = COPIERS[how](env)
    assert twin.agent_selection == env.agent_selection

    def run(aec):
        out = []
        for _ in range(3 * 400):
            if not aec.agents:
                break
            aec.step(None if any(aec.last()[2:4]) else 0)
            out.append(aec.unwrapped.world.robot_positions.tobytes())
        return out

    assert run(twin) == run(env)


def test_a_copy_before_reset_is_a_fresh_env():
    env = ost_v0.parallel_env(n_robots=2, n_objects=3, n_max=2)
    twin = copy.deepcopy(env)
    with pytest.raises(RuntimeError, match="reset"):
        twin.step({})
    env.reset(seed=1), twin.reset(seed=1)
    assert advance(env, 200) == advance(twin, 200)


_MARKERS = {id(LEARNED), id(SCRIPTED)}
"""Module-level stateless markers every env binds to: sharing them shares no state."""
_IMMUTABLE = (type, types.ModuleType, types.FunctionType, types.BuiltinFunctionType, str)
_IMMUTABLE += (bytes, int, float, complex, bool, type(None), frozenset, types.CodeType)


def _reachable(root):
    """Every Python object reachable from ``root`` (through gc referents), but classes, modules,
    functions and scalars."""
    seen, stack = {}, [root]
    while stack:
        obj = stack.pop()
        if id(obj) in seen or isinstance(obj, _IMMUTABLE):
            continue
        seen[id(obj)] = obj
        if id(obj) in _MARKERS:
            continue
        if _frozen(obj) and hasattr(obj, "__dict__"):
            # its attributes, not the dict that holds them: that dict cannot be changed through
            # the object, and whether it exists at all depends on what has looked at it before
            # (a deepcopy or a pickle anywhere in the process makes one for each object it copies)
            stack.extend(vars(obj).values())
        else:
            stack.extend(gc.get_referents(obj))
    return seen


def _frozen(obj) -> bool:
    return dataclasses.is_dataclass(obj) and type(obj).__dataclass_params__.frozen  # type: ignore[union-attr]


def _immutable(obj) -> bool:
    if isinstance(obj, tuple | enum.Enum | np.dtype):
        return True
    if _frozen(obj):
        return True
    return id(obj) in _MARKERS


@pytest.mark.parametrize("how", list(COPIERS))
def test_a_copy_shares_no_mutable_object(how):
    env = ost_v0.parallel_env(learned_modules=("cooperation",), record_trace=True)
    env.reset(seed=1)
    advance(env, 150)
    twin = COPIERS[how](env)
    mine, theirs = _reachable(env), _reachable(twin)
    assert len(mine) > 500  # the walk reaches the env's parts (world, manager, channel, ...)
    shared = [mine[i] for i in mine.keys() & theirs.keys()]
    assert [o for o in shared if not _immutable(o)] == []
