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


def direct_run(seed: int, ticks: int) -> tuple[list[np.ndarray], list[np.ndarray]]:
    """The oracle: the same env stepped directly with zero velocities."""
    env = motion_env()
    env.reset(seed=seed)
    rewards, states = [], []
    for _ in range(ticks):
        _, r, _, _, infos = env.step({a: np.zeros(2) for a in env.agents})
        rewards.append(np.array([r[a] for a in env.possible_agents]))
        states.append(np.array([infos[a]["state"] for a in env.possible_agents]))
    return rewards, states


def test_a_rollout_carries_the_env_s_rewards_and_infos() -> None:
    env = PettingZooWrapper(env=motion_env(), return_state=True, seed=7)

    def zero_velocity(td):  # a policy TorchRL calls with the current tensordict
        td["robot", "action"] = torch.zeros(
            2, 2, dtype=env.full_action_spec["robot", "action"].dtype
        )
        return td

    ticks = motion_episode_steps()  # one whole episode
    rollout = env.rollout(ticks, policy=zero_velocity, break_when_any_done=False)
    assert rollout.batch_size == torch.Size([ticks])
    rewards, states = direct_run(seed=7, ticks=ticks)
    got_rewards = rollout["next", "robot", "reward"].squeeze(-1).numpy()
    np.testing.assert_allclose(got_rewards, np.stack(rewards), rtol=0, atol=1e-7)
    got_states = rollout["next", "robot", "info", "state"].numpy()
    np.testing.assert_array_equal(got_states, np.stack(states))
    # the last tick is the time limit: truncated, not terminated
    assert rollout["next", "robot", "truncated"][-1].all()
    assert not rollout["next", "robot", "terminated"].any()
