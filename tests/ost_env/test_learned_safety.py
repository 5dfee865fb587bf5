"""Item 9 of the decision channel: safety does not depend on the policy. Random masked policies
in every combination of learned modules keep the world's invariants on every tick, and no robot
hangs on a decision: every episode ends by completion or truncation."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from learned import play, random_policy
from test_episodes import Invariants

from ost_env import ost_v0
from ost_env.world.physics import DELIVERED

COMBINATIONS = [
    c for k in (1, 2, 3) for c in itertools.combinations(("search", "motion", "cooperation"), k)
]


class Checked(Invariants):
    """The episode invariants, plus: a delivered object stays delivered."""

    def __init__(self, env):
        super().__init__(env)
        self.delivered: set[int] = set()
        self.last_tick = 0

    def __call__(self, env):
        # "Moved only with n_i holders" compares consecutive ticks; a decision-mode step that ran
        # several ticks is checked for everything else only.
        done = env.tick - 1 if env.pending() else env.tick
        if done - self.last_tick != 1 and self.origin is not None:
            self.before = env.world.object_positions.copy()
        self.last_tick = done
        super().__call__(env)
        status = env.world.object_status
        assert all(status[j] == DELIVERED for j in self.delivered), "an object left delivery"
        self.delivered |= {j for j in range(env.world.n_objects) if status[j] == DELIVERED}


def check(learned, config, seeds, mode="tick"):
    env = ost_v0.parallel_env(**config, learned_modules=learned, step_mode=mode)
    for seed in seeds:
        invariants = Checked(env)
        run = play(env, seed, random_policy(np.random.default_rng(seed)), on_tick=invariants)
        record = run["record"]
        assert run["decisions"] > 0
        assert record["completed"] or record["ticks"] == env.max_cycles
        if mode == "tick":
            assert invariants.ticks == record["ticks"]  # every tick was checked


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
