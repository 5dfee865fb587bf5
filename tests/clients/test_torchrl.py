"""TorchRL's ``PettingZooWrapper`` (and so BenchMARL): specs built from ``reset()`` infos pass
``check_env_specs``, and a rollout carries the env's own rewards and infos through unchanged."""

from __future__ import annotations

import numpy as np
import pytest
from client_scenes import require

torch = require("torch")
require("torchrl")

from client_scenes import cooperation_env, motion_env, motion_episode_steps  # noqa: E402
from torchrl.envs.libs.pettingzoo import PettingZooWrapper  # noqa: E402
from torchrl.envs.utils import check_env_specs  # noqa: E402

pytestmark = [
    pytest.mark.clients,
    # TorchRL warns on every PettingZoo but the one it was tested with (1.24.3): its own notice
    pytest.mark.filterwarnings("ignore:PettingZoo in TorchRL is tested using version"),
]

SCENES = {"motion": motion_env, "cooperation": cooperation_env}


@pytest.mark.parametrize("scene", sorted(SCENES))
def test_check_env_specs(scene: str) -> None:
    env = PettingZooWrapper(env=SCENES[scene](), return_state=True, seed=0)
    check_env_specs(env, seed=0)
    group = env.group_map
    assert group == {"robot": ["robot_0", "robot_1"]}
    info = env.observation_spec["robot", "info"]
    assert set(info.keys()) >= {"state", "last_rule", "delivered"}


class ResetSpy:
    """The env with a log of the seeds its resets were given (TorchRL seeds the first and
    resets unseeded after it)."""

    def __init__(self) -> None:
        self.env = motion_env()
        self.seeds: list[int | None] = []
        reset = self.env.reset

        def logged(seed=None, options=None):
            self.seeds.append(seed)
            return reset(seed=seed, options=options)

        self.env.reset = logged  # type: ignore[method-assign]


def direct_run(resets: list[int | None], ticks: int) -> tuple[np.ndarray, np.ndarray]:
    """The oracle: the same env, reset with the same seeds in the same order, then stepped
    directly with zero velocities."""
    env = motion_env()
    for seed in resets:
        env.reset(seed=seed)
    rewards, states = [], []
    for _ in range(ticks):
        _, r, _, _, infos = env.step({a: np.zeros(2) for a in env.agents})
        rewards.append(np.array([r[a] for a in env.possible_agents]))
        states.append(np.array([infos[a]["state"] for a in env.possible_agents]))
    return np.stack(rewards), np.stack(states)


def rollout(seed: int, ticks: int) -> tuple[object, list[int | None]]:
    spy = ResetSpy()
    env = PettingZooWrapper(env=spy.env, return_state=True, seed=seed)

    def zero_velocity(td):  # a policy TorchRL calls with the current tensordict
        td["robot", "action"] = torch.zeros(
            2, 2, dtype=env.full_action_spec["robot", "action"].dtype
        )
        return td

    return env.rollout(ticks, policy=zero_velocity, break_when_any_done=False), spy.seeds


def test_a_rollout_carries_the_env_s_rewards_and_infos() -> None:
    ticks = motion_episode_steps()  # one whole episode
    played, resets = rollout(7, ticks)
    assert resets[0] == 7 and None in resets  # seeded once, then reset unseeded
    assert played.batch_size == torch.Size([ticks])
    rewards, states = direct_run(resets, ticks)
    got_rewards = played["next", "robot", "reward"].squeeze(-1).numpy()
    np.testing.assert_allclose(got_rewards, rewards, rtol=0, atol=1e-7)
    got_states = played["next", "robot", "info", "state"].numpy()
    np.testing.assert_array_equal(got_states, states)
    # the last tick is the time limit: truncated, not terminated
    assert played["next", "robot", "truncated"][-1].all()
    assert not played["next", "robot", "terminated"].any()


def test_the_same_seed_replays_the_same_rollout() -> None:
    """TorchRL seeds the env once and resets it unseeded: the env's seed stream makes that
    reproducible (it drew fresh entropy per reset before, and 1 run in 4 differed)."""
    ticks = motion_episode_steps()
    first, _ = rollout(3, ticks)
    for _ in range(3):
        again, _ = rollout(3, ticks)
        for key in (("next", "robot", "observation"), ("next", "robot", "info", "state")):
            assert bool((again[key] == first[key]).all()), key
