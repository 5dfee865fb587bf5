"""PettingZoo's checkers with learned modules bound (issue 7, "Done when").

The kit samples ``action_space(agent).sample(mask=obs["action_mask"])`` when the observation has
that key, so learned cooperation and search modules run with ``illegal_action="raise"``: every
sampled action must be open. With motion, whose velocity cannot be masked, the kit samples
unmasked and ``illegal_action="noop"`` maps closed decisions to the script. Each run counts the
decisions the kit answered, so a pass means decisions were taken, not only no-ops.
"""

from __future__ import annotations

import warnings
from collections.abc import Mapping
from typing import Any

import pytest
from pettingzoo.utils.conversions import parallel_to_aec

from ost_env.env import OSTParallelEnv

with warnings.catch_warnings():  # PettingZoo's own import-time DeprecationWarning
    warnings.filterwarnings("ignore", category=DeprecationWarning, module=r"pettingzoo\.")
    warnings.filterwarnings("ignore", message=r".*old environment creation API.*")
    from pettingzoo.test import api_test, parallel_api_test, seed_test

BASE: dict[str, Any] = {"n_robots": 3, "n_objects": 4, "n_max": 2}
SHORT = {"step_mode": "decision", "max_cycles": 400}
"""A random policy may decline every offer: one decision step could run to max_cycles."""
CONFIGS: dict[str, dict[str, Any]] = {
    "cooperation-tick": {"learned_modules": ("cooperation",), "step_mode": "tick"},
    "cooperation-decision": {"learned_modules": ("cooperation",), **SHORT},
    "cooperation-robot-1": {"learned_modules": {"cooperation": [1]}, **SHORT},
    "search-decision": {"learned_modules": ("search",), **SHORT},
    "search-cooperation-tick": {"learned_modules": ("search", "cooperation"), "step_mode": "tick"},
    "motion-tick": {"learned_modules": ("motion",), "illegal_action": "noop"},
    "search-motion-decision": {
        "learned_modules": ("search", "motion"),
        "illegal_action": "noop",
        **SHORT,
    },
    "motion-cooperation-decision": {
        "learned_modules": ("motion", "cooperation"),
        "illegal_action": "noop",
        **SHORT,
    },
}
CYCLES = {"tick": 300, "decision": 25}
"""Cycles per checker run: in tick mode enough ticks for cooperation decisions to come (an AEC
cycle is one agent's turn, so there the AEC runs take ``n_robots`` times as many)."""
# The kit's style advice for observations and actions that are not a plain Box / Discrete: a
# Dict with "observation" and "action_mask" is PettingZoo's own convention for masked actions
# (its classic envs are exempted by name), and motion + a discrete module is a Dict action.
KIT_ADVICE = (
    r"(Observation|Action) space for each agent probably should be gymnasium\.spaces\.box"
    r"|Observation is not a NumPy array"
)


class Counting(OSTParallelEnv):
    """The env, counting the learned decisions its steps answer. The kit resets unseeded: here
    those resets take the seeds 100, 101, ... so that every run of the test is the same."""

    answered = 0
    next_seed = 100

    def reset(self, seed: int | None = None, options: Mapping[str, Any] | None = None) -> Any:
        if seed is None:
            seed, self.next_seed = self.next_seed, self.next_seed + 1
        return super().reset(seed=seed, options=options)

    def step(self, actions: Mapping[str, Any]) -> Any:
        self.answered += len(self.pending())
        return super().step(actions)


def make(name: str) -> Counting:
    env = Counting(**BASE, **CONFIGS[name])
    env.action_space(env.possible_agents[0]).seed(0)  # one space object, shared by the agents
    return env


def cycles(name: str, aec: bool = False) -> int:
    mode = CONFIGS[name].get("step_mode", "tick")
    return CYCLES[mode] * (BASE["n_robots"] if aec and mode == "tick" else 1)


@pytest.fixture(autouse=True)
def _warnings_are_errors() -> Any:
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        warnings.filterwarnings("ignore", message=KIT_ADVICE)
        yield


@pytest.mark.parametrize("name", list(CONFIGS))
def test_parallel_api_test(name: str) -> None:
    env = make(name)
    parallel_api_test(env, num_cycles=cycles(name))
    assert env.answered > 0


@pytest.mark.parametrize("name", list(CONFIGS))
def test_api_test_on_aec(name: str) -> None:
    env = make(name)
    api_test(parallel_to_aec(env), num_cycles=cycles(name, aec=True))
    assert env.answered > 0


def test_the_mask_key_follows_the_action_space() -> None:
    """``action_mask`` masks the action space itself; beside motion's Box the discrete part's
    mask is ``decision_mask``; motion alone has none."""
    keys = {}
    for learned in (("cooperation",), ("search",), ("motion",), ("motion", "cooperation")):
        env = OSTParallelEnv(**BASE, learned_modules=learned, step_mode="decision")
        observations, _ = env.reset(seed=0)
        space = env.observation_space("robot_0")
        keys[learned] = set(space.spaces)
        while env.agents and not env.pending():
            observations, *_ = env.step({a: env.scripted_action(a) for a in env.agents})
        for a, obs in observations.items():
            assert set(obs) == keys[learned] and space.contains(obs)
            for key in {"action_mask", "decision_mask"} & set(obs):
                assert (obs[key] == env.action_mask(a)).all()
    assert keys == {
        ("cooperation",): {"observation", "action_mask"},
        ("search",): {"observation", "action_mask"},
        ("motion",): {"observation"},
        ("motion", "cooperation"): {"observation", "decision_mask"},
    }


@pytest.mark.parametrize("name", ["cooperation-decision", "motion-tick"])
def test_seed_test(name: str) -> None:
    seed_test(lambda: parallel_to_aec(OSTParallelEnv(**BASE, **CONFIGS[name])), num_cycles=60)
