"""Whole scripted episodes, checked physically on every tick (see :mod:`ost_env.invariants`):
holders at their places, no overlaps, no body faster than its top speed, everything inside the
area."""

from __future__ import annotations

import pytest

from ost_env import ost_v0
from ost_env.invariants import run_checked

# Episodes where, before carrying was rigid, (all actions 0, script hcp):
REPROS = [
    # a holder was caught on resting object 6 while object 4 went on: 3.19 m from its place
    ({}, 9232),
    # two holders of one object (robots 0.5 m across) were 0.49 m into each other
    ({}, 6075),
    # a holder 0.35 m from its place, and a carried object 0.33 m into a resting one
    ({"n_robots": 8}, 5717),
    # a holder moved 0.295 m in one tick, 2.95 times a free robot's top speed
    ({"n_robots": 6}, 5),
]


@pytest.mark.parametrize(("config", "seed"), REPROS)
def test_repro_episode_keeps_every_tolerance(config: dict[str, int], seed: int) -> None:
    env = ost_v0.parallel_env(**config)
    record, check = run_checked(env, seed)
    assert check.violations() == []
    assert check.tick == record["ticks"] and check.grip.seen > 0
    assert record["completed"]


# Episodes of the stress grid where a carried group squeezed a free robot against something
# that could not give way (before such robots became obstacles, ost_env.world.cornered):
SQUEEZES = [
    # a holder dragged 0.30 m from its place, a robot 6 cm into a resting object
    ({"n_robots": 7, "n_max": 7}, 57),
    # a free robot shot out of the squeeze at 2.27 times its top speed
    ({"n_robots": 8, "n_max": 8}, 85),
    # one tick at 1.504 times a free robot's top speed (tolerance 1.5)
    ({"n_robots": 3, "n_max": 3}, 89),
    # a holder 0.01269 m from its place (tolerance 0.0125)
    ({"n_robots": 8}, 7),
]


@pytest.mark.slow
@pytest.mark.parametrize(("config", "seed"), SQUEEZES)
def test_squeeze_episode_keeps_every_tolerance(config: dict[str, int], seed: int) -> None:
    env = ost_v0.parallel_env(**config)
    record, check = run_checked(env, seed)
    assert check.violations() == []
    assert record["completed"]


# A stress grid: the default scene, larger teams, objects needing the whole team, depots.
GRID = [
    ({}, range(30)),
    ({"n_robots": 8}, range(10)),
    ({"n_robots": 6, "n_max": 6}, range(6)),
    ({"n_robots": 8, "n_objects": 16, "n_max": 4}, range(4)),
    ({"n_robots": 6, "n_objects": 10, "depots": True}, range(4)),
]


@pytest.mark.slow
@pytest.mark.parametrize(("config", "seeds"), GRID)
def test_stress_grid_keeps_every_tolerance(config: dict[str, object], seeds: range) -> None:
    """Physics only: an episode that stalls for other reasons is still checked to its end."""
    env = ost_v0.parallel_env(**config)
    bad = {}
    for seed in seeds:
        _, check = run_checked(env, seed)
        if check.violations():
            bad[seed] = check.violations()
    assert bad == {}
