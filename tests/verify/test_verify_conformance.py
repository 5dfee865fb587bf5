"""Issue 12 item 6: every rule the real env fires in recorded episodes is a step the model
takes: the same (state, event, rule, next state) occurs in the explored graph. A firing the
model never makes would show a behaviour of the world the abstract world leaves out."""

from __future__ import annotations

import pytest

from ost_env.env import OSTParallelEnv
from protocols import load
from protocols.verify.explore import explore, scenes
from protocols.verify.model import System


def _model_firings(script: str, sizes: list[tuple[int, int, int]]) -> set[tuple[str, ...]]:
    out: set[tuple[str, ...]] = set()
    for robots, objects, n_max in sizes:
        system = System(load(script), robots, approach_failures=True)
        out |= explore(system, scenes(robots, objects, n_max)).fired
    return out


def _episode_firings(script: str, robots: int, objects: int, n_max: int, seed: int):
    env = OSTParallelEnv(
        script=script, record_trace=True, n_robots=robots, n_objects=objects, n_max=n_max
    )
    env.reset(seed=seed)
    while env.agents:
        env.step({a: 0 for a in env.agents})
    return [(f.state, f.event, f.rule, f.next_state) for f in env.manager.engine.firings]


def test_a_firing_outside_the_model_is_caught():
    # the check can fail: the model of N = 2 with one n = 1 object never rejects a replier
    model = _model_firings("hcp", [(2, 1, 1)])
    fired = _episode_firings("hcp", 4, 8, 3, seed=0)
    assert {f for f in fired if f not in model}


@pytest.mark.slow
def test_recorded_episodes_fire_only_model_steps():
    """Episodes of the sizes the model explored (N = 2, M = 2 and N = 3, M = 1, n_max = 2).
    Larger episodes fire steps these sizes cannot reach (a HELPING robot deferring a second
    owner's help request, H7, needs two other owners), and larger models do not finish."""
    sizes = [(2, 2, 2), (3, 1, 2)]
    model = _model_firings("hcp", sizes)
    outside: dict[tuple[str, ...], int] = {}
    total = 0
    for robots, objects, n_max in sizes:
        for seed in range(20):
            for f in _episode_firings("hcp", robots, objects, n_max, seed):
                total += 1
                if f not in model:
                    outside[f] = outside.get(f, 0) + 1
    assert total > 300  # many rules fired over 40 episodes
    assert outside == {}
