"""Item 9 of the decision channel: safety does not depend on the policy. Random masked policies
in every combination of learned modules keep the world's invariants on every tick, and no robot
hangs on a decision: every episode ends by completion or truncation."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from learned import play, random_policy

from ost_env import ost_v0
from ost_env.invariants import watch
from ost_env.world.physics import DELIVERED

COMBINATIONS = [
    c for k in (1, 2, 3) for c in itertools.combinations(("search", "motion", "cooperation"), k)
]


class Watched:
    """A policy that, at the first step of each episode, puts the world under an invariant
    check (:mod:`ost_env.invariants`: every world tick, the multi-tick steps of decision mode
    included); ``on_tick`` adds that a delivered object stays delivered."""

    def __init__(self, policy):
        self.policy = policy
        self.world = None
        self.check = None
        self.delivered: set[int] = set()

    def __call__(self, env):
        if env.world is not self.world:
            self.world, self.check = env.world, watch(env.world)
        return self.policy(env)

    def on_tick(self, env):
        status = env.world.object_status
        assert all(status[j] == DELIVERED for j in self.delivered), "an object left delivery"
        self.delivered |= {j for j in range(env.world.n_objects) if status[j] == DELIVERED}


def check(learned, config, seeds, mode="tick"):
    env = ost_v0.parallel_env(**config, learned_modules=learned, step_mode=mode)
    for seed in seeds:
        watched = Watched(random_policy(np.random.default_rng(seed)))
        run = play(env, seed, watched, on_tick=watched.on_tick)
        record = run["record"]
        assert run["decisions"] > 0
        assert record["completed"] or record["ticks"] == env.max_cycles
        assert watched.check is not None and watched.check.violations() == []
        assert watched.check.tick == record["ticks"]  # every tick was checked


@pytest.mark.parametrize("learned", COMBINATIONS, ids="+".join)
def test_random_masked_policies_keep_the_invariants(learned):
    check(learned, {"n_robots": 3, "n_objects": 4, "n_max": 3, "max_cycles": 800}, range(2))


@pytest.mark.slow
@pytest.mark.parametrize("learned", COMBINATIONS, ids="+".join)
@pytest.mark.parametrize("mode", ["tick", "decision"])
def test_random_masked_policies_keep_the_invariants_on_many_seeds(learned, mode):
    for config in (
        {"max_cycles": 3000},
        {"n_robots": 6, "n_objects": 10, "n_max": 4, "max_cycles": 2000},
        {"n_robots": 2, "n_objects": 5, "n_max": 2, "max_cycles": 3000},
    ):
        check(learned, config, range(8), mode)
