"""Copies of an env (pickle, cloudpickle, deepcopy) at any point are independent envs that go
on exactly as the original does."""

from __future__ import annotations

import copy
import pickle

import cloudpickle
import pytest
from learned import scripted_policy

from ost_env import ost_v0

COPIERS = {
    "deepcopy": copy.deepcopy,
    "pickle": lambda env: pickle.loads(pickle.dumps(env)),
    "cloudpickle": lambda env: cloudpickle.loads(cloudpickle.dumps(env)),
}


def advance(env, ticks):
    """Step until ``ticks`` more ticks have run (or the episode ends); the positions after
    every step."""
    out = []
    goal = env.tick + ticks
    while env.agents and env.tick < goal:
        env.step(scripted_policy(env))
        out.append(env.world.robot_positions.tobytes() + env.world.object_positions.tobytes())
    return out


SCENES = {
    "fresh": ({}, 0, False),
    "rendered": ({}, 250, True),
    "paused": ({"learned_modules": ("cooperation",)}, 120, False),  # may be paused mid-tick
    "motion": ({"learned_modules": ("motion",), "n_robots": 3, "n_objects": 4}, 60, False),
}
CASES = [("deepcopy", s) for s in SCENES] + [
    (how, s) for how in ("pickle", "cloudpickle") for s in ("rendered", "paused")
]


@pytest.mark.parametrize("how,scene", CASES)
def test_a_copy_goes_on_exactly_as_the_original(how, scene):
    config, warmup, render = SCENES[scene]
    env = ost_v0.parallel_env(**config, render_mode="rgb_array" if render else None)
    env.reset(seed=5)
    advance(env, warmup)
    if render:
        env.render()
    twin = COPIERS[how](env)
    assert twin is not env and twin.world is not env.world
    assert (twin.tick, twin.pending().keys()) == (env.tick, env.pending().keys())
    # the copy first: the original must not move while the copy runs, and vice versa
    tick = env.tick
    copied = advance(twin, 1000)
    assert env.tick == tick and env.services.tick == tick
    original = advance(env, 1000)
    assert copied == original and len(original) > 0
    assert twin.services.tick == twin.tick


def test_a_copy_before_reset_is_a_fresh_env():
    env = ost_v0.parallel_env(n_robots=2, n_objects=3, n_max=2)
    twin = copy.deepcopy(env)
    with pytest.raises(RuntimeError, match="reset"):
        twin.step({})
    env.reset(seed=1), twin.reset(seed=1)
    assert advance(env, 200) == advance(twin, 200)
