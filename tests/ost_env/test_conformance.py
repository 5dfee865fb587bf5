"""PettingZoo conformance of ost_v0: every checker of pettingzoo.test, and what they miss.

The checkers prove less than their names say (see shared/notes/engineering.md): they run here on
fresh env instances under ``warnings.simplefilter("error")``, and the checks they skip
(observations in their space, dtype, finiteness, cached spaces, reset infos, cleared agents,
``state()`` in ``state_space``) are made explicitly.
"""

from __future__ import annotations

import warnings
from typing import Any

import numpy as np
import pettingzoo
import pytest
from gymnasium import spaces
from pettingzoo.utils.conversions import parallel_to_aec

import ost_env
from ost_env import ost_v0

# Importing pettingzoo.test loads pettingzoo.classic through its deprecated creation API, which
# warns at import time; that warning is PettingZoo's own, not ours.
with warnings.catch_warnings():
    warnings.filterwarnings("ignore", category=DeprecationWarning, module=r"pettingzoo\.")
    warnings.filterwarnings("ignore", message=r".*old environment creation API.*")
    from pettingzoo.test import (
        api_test,
        max_cycles_test,
        parallel_api_test,
        seed_test,
        state_test,
    )

SCENE = [
    ((3.0, 3.0), (15.0, 15.0), 1),
    ((12.0, 5.0), (2.0, 18.0), 2),
    ((6.0, 14.0), (14.0, 4.0), 1),
]

CONFIGS: dict[str, dict[str, Any]] = {
    "default": {},
    "two-robots": {"n_robots": 2, "n_max": 2, "n_objects": 3},
    "six-robots-depots": {"n_robots": 6, "n_objects": 4, "n_max": 2, "depots": True},
    "explicit-scene": {"n_robots": 2, "objects": SCENE},
    "hcp-literal": {"script": "hcp-literal"},
}
IDS = list(CONFIGS)
CYCLES = 60
"""Cycles for the checkers in the default run; the slow run uses their own defaults."""


def make(name: str, **extra: Any) -> ost_env.OSTParallelEnv:
    return ost_v0.parallel_env(**CONFIGS[name], **extra)


@pytest.fixture(autouse=True)
def _warnings_are_errors() -> Any:
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        yield


def zero_actions(env: ost_env.OSTParallelEnv) -> dict[str, int]:
    return {a: 0 for a in env.agents}


# -- PettingZoo's checkers -----------------------------------------------------------------------
@pytest.mark.parametrize("name", IDS)
def test_parallel_api_test(name: str) -> None:
    parallel_api_test(make(name), num_cycles=CYCLES)


@pytest.mark.parametrize("name", IDS)
def test_api_test_on_aec(name: str) -> None:
    api_test(parallel_to_aec(make(name)), num_cycles=CYCLES)


@pytest.mark.parametrize("name", IDS)
def test_seed_test(name: str) -> None:
    seed_test(lambda: parallel_to_aec(make(name)), num_cycles=CYCLES)


@pytest.mark.parametrize("name", IDS)
def test_state_test(name: str) -> None:
    state_test(parallel_to_aec(make(name)), make(name), num_cycles=CYCLES // 3)


def test_max_cycles_test() -> None:
    max_cycles_test(ost_v0)


@pytest.mark.slow
@pytest.mark.parametrize("name", IDS)
def test_checkers_full_length(name: str) -> None:
    parallel_api_test(make(name))
    api_test(parallel_to_aec(make(name)))
    seed_test(lambda: parallel_to_aec(make(name)))
    state_test(parallel_to_aec(make(name)), make(name), num_cycles=200)


# -- the registry --------------------------------------------------------------------------------
# PettingZoo has a registry from 1.27 on; the declared range starts lower (AgileRL pins < 1.27)
needs_registry = pytest.mark.skipif(
    not hasattr(pettingzoo, "make"), reason="this PettingZoo has no registry (< 1.27)"
)


@needs_registry
def test_registry_make_parallel() -> None:
    env = pettingzoo.make("parallel", ost_env.ENV_ID, n_robots=2, n_max=2, n_objects=2)
    assert isinstance(env, ost_env.OSTParallelEnv)
    observations, infos = env.reset(seed=3)
    assert set(observations) == set(infos) == set(env.possible_agents) == {"robot_0", "robot_1"}
    for _ in range(20):
        observations, *_ = env.step(zero_actions(env))
    assert env.tick == 20
    for a, obs in observations.items():
        assert env.observation_space(a).contains(obs)
    env.close()


@needs_registry
def test_registry_make_passes_max_cycles_and_aec() -> None:
    env = pettingzoo.make("parallel", ost_env.ENV_ID, max_cycles=5, n_robots=2, n_max=1)
    env.reset(seed=0)
    steps = 0
    while env.agents:
        _, _, terminations, truncations, _ = env.step(zero_actions(env))
        steps += 1
    assert steps == 5 and all(truncations.values()) and not any(terminations.values())

    aec = pettingzoo.make("aec", ost_env.ENV_ID, n_robots=2, n_max=1, max_cycles=3)
    aec.reset(seed=0)
    turns = {a: 0 for a in aec.possible_agents}
    for agent in aec.agent_iter():
        _, _, termination, truncation, _ = aec.last()
        turns[agent] += 1
        aec.step(None if termination or truncation else 0)
    assert aec.agents == []
    assert turns == {a: 3 + 1 for a in aec.possible_agents}  # 3 cycles, then the dead step


# -- what the checkers do not check --------------------------------------------------------------
@pytest.mark.parametrize("name", IDS)
def test_observations_in_space_float32_finite(name: str) -> None:
    env = make(name)
    for seed in (0, 1, 2):
        observations, _ = env.reset(seed=seed)
        check_observations(env, observations)
        previous = observations
        for _ in range(300):
            if not env.agents:
                break
            observations, *_ = env.step(zero_actions(env))
            check_observations(env, observations)
            for a in env.possible_agents:  # fresh arrays every step, not reused buffers
                assert not np.shares_memory(observations[a], previous[a])
            previous = observations
        state = env.state()
        assert state.dtype == np.float32 and np.isfinite(state).all()
        assert env.state_space.contains(state)


def check_observations(env: ost_env.OSTParallelEnv, observations: dict[str, Any]) -> None:
    assert list(observations) == env.possible_agents
    arrays = list(observations.values())
    for a, obs in observations.items():
        space = env.observation_space(a)
        assert isinstance(obs, np.ndarray) and obs.dtype == np.float32, (a, type(obs))
        assert obs.shape == space.shape
        assert np.isfinite(obs).all(), (a, obs)
        assert space.contains(obs), (a, obs[(obs < space.low) | (obs > space.high)])
    for i in range(len(arrays)):  # no two agents share one buffer
        for j in range(i + 1, len(arrays)):
            assert not np.shares_memory(arrays[i], arrays[j])


@pytest.mark.parametrize("name", ["two-robots", "explicit-scene"])
def test_state_in_state_space_every_step(name: str) -> None:
    env = make(name)
    env.reset(seed=5)
    space = env.state_space
    assert isinstance(space, spaces.Box)
    for _ in range(200):
        state = env.state()
        assert state.shape == space.shape and state.dtype == np.float32
        assert np.isfinite(state).all() and space.contains(state)
        env.step(zero_actions(env))


@pytest.mark.parametrize("name", IDS)
def test_spaces_are_cached(name: str) -> None:
    env = make(name)
    for a in env.possible_agents:
        assert env.observation_space(a) is env.observation_space(a)
        assert env.action_space(a) is env.action_space(a)
    env.reset(seed=0)
    env.step(zero_actions(env))
    for a in env.possible_agents:
        assert env.observation_space(a) is env.observation_spaces[a]
        assert env.action_space(a) is env.action_spaces[a]


@pytest.mark.parametrize("name", IDS)
def test_reset_infos_keyed_by_every_agent(name: str) -> None:
    env = make(name)
    observations, infos = env.reset(seed=0)
    assert env.agents == env.possible_agents
    assert list(observations) == list(infos) == env.possible_agents
    for info in infos.values():
        assert isinstance(info, dict) and "state" in info


def test_agents_cleared_after_termination() -> None:
    env = ost_v0.parallel_env(
        n_robots=2,
        objects=[((5.0, 6.0), (8.0, 6.0), 1)],
        max_cycles=2000,
        record_in_infos=True,
    )
    env.reset(seed=0)
    while env.agents:
        _, rewards, terminations, truncations, infos = env.step(zero_actions(env))
    assert env.agents == []
    assert all(terminations.values()) and not any(truncations.values())
    assert set(rewards) == set(infos) == set(env.possible_agents)
    for info in infos.values():
        assert "episode" not in info  # Gymnasium's and SB3's monitors own that key
        assert info["ost_episode"] == env.episode_record()
        assert info["ost_episode"]["completed"] is True
        assert info["ost_episode"]["delivered"] == 1
    assert env.tick < 2000


def test_agents_cleared_after_truncation() -> None:
    env = make("two-robots", max_cycles=7)
    env.reset(seed=0)
    for step in range(7):
        assert env.agents == env.possible_agents, step
        _, _, terminations, truncations, infos = env.step(zero_actions(env))
    assert env.agents == []
    assert all(truncations.values()) and not any(terminations.values())
    assert all("ost_episode" not in info for info in infos.values())  # record_in_infos is off
    assert env.episode_record()["ticks"] == 7
    # a new episode brings every agent back
    env.reset(seed=1)
    assert env.agents == env.possible_agents


def test_reset_tolerates_unknown_options() -> None:
    env = make("two-robots")
    plain, _ = env.reset(seed=4)
    with_options, infos = env.reset(seed=4, options={"options": 1})
    assert set(infos) == set(env.possible_agents)
    for a in env.possible_agents:
        assert plain[a].tobytes() == with_options[a].tobytes()


def test_step_returns_python_scalars() -> None:
    env = make("two-robots")
    env.reset(seed=0)
    _, rewards, terminations, truncations, _ = env.step(zero_actions(env))
    for a in env.possible_agents:
        assert type(rewards[a]) is float
        assert type(terminations[a]) is bool and type(truncations[a]) is bool
