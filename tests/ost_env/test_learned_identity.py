"""Item 5 of the decision channel: a policy that answers every learned decision with the
script's choice plays exactly the all-scripted episode, for every module and both step modes."""

from __future__ import annotations

import functools

import pytest
from learned import play, scripted_policy

from ost_env import ost_v0

CONFIGS = {
    "default": {},
    "dense": {"n_robots": 3, "n_objects": 6, "n_max": 3, "area_width": 10.0, "area_height": 10.0},
    "wide": {
        "n_robots": 6,
        "n_objects": 8,
        "n_max": 4,
        "latency": 3,
        "priority": "object-size",
        "max_cycles": 6000,
    },
}
LEARNED = [
    ("cooperation",),
    ("motion",),
    ("search",),
    ("search", "cooperation"),
    ("search", "motion", "cooperation"),
]


@functools.cache
def scripted_run(name: str, seed: int) -> tuple[dict, list]:
    base = ost_v0.parallel_env(**CONFIGS[name], record_trace=True)
    run = play(base, seed)
    return run, base.trace()[1:]


def check_identity(name: str, seeds: range, learned: tuple[str, ...], mode: str) -> None:
    config = CONFIGS[name]
    env = ost_v0.parallel_env(**config, record_trace=True, learned_modules=learned, step_mode=mode)
    for seed in seeds:
        scripted, trace = scripted_run(name, seed)
        learned_run = play(env, seed, scripted_policy)
        assert learned_run["decisions"] > 0, "nothing was decided: the test proves nothing"
        record = dict(learned_run["record"])
        expected = dict(scripted["record"])
        for key in ("config_digest", "learned_modules", "step_mode"):
            record.pop(key), expected.pop(key)
        assert record == expected
        assert trace == env.trace()[1:]  # [0]: the header, with the config
        for tick, where in learned_run["positions"].items():
            assert where == scripted["positions"][tick], f"seed {seed}: tick {tick} differs"
        if mode == "decision":
            # ticks no policy sees run inside a step: one step per decision batch, + the last
            assert learned_run["steps"] == learned_run["batches"] + 1
        else:
            assert len(learned_run["positions"]) == scripted["record"]["ticks"]


@pytest.mark.parametrize(
    "name,learned,mode",
    [
        ("default", ("cooperation",), "tick"),
        ("dense", ("cooperation",), "decision"),
        ("dense", ("motion",), "tick"),
        ("dense", ("search",), "tick"),
        ("wide", ("search", "motion", "cooperation"), "decision"),
    ],
)
def test_scripted_answers_reproduce_the_scripted_episode(name, learned, mode):
    check_identity(name, range(1), learned, mode)


@pytest.mark.slow
@pytest.mark.parametrize("name", CONFIGS)
@pytest.mark.parametrize("learned", LEARNED, ids="+".join)
def test_scripted_answers_reproduce_the_scripted_episode_on_twenty_seeds(name, learned):
    check_identity(name, range(20), learned, "decision")
    check_identity(name, range(20, 23), learned, "tick")
