"""stable-baselines3 through SuperSuit (every robot a vec-env slot) and through the project's
own adapter ``train.vec_env.OSTVecEnv``: PPO learns across episode ends, with and without SB3's
monitor, on an env that was reset (so copied by SuperSuit after a reset)."""

from __future__ import annotations

import warnings

import pytest
from client_scenes import require

require("stable_baselines3")
ss = require("supersuit")

from client_scenes import MAX_CYCLES, is_robot_return, motion_env, motion_episode_steps  # noqa: E402
from stable_baselines3 import PPO  # noqa: E402
from stable_baselines3.common.vec_env import VecMonitor  # noqa: E402

pytestmark = pytest.mark.clients


def supersuit_vec_env(n_copies: int, reset_first: bool):
    env = motion_env()
    if reset_first:  # PettingZoo's SB3 tutorial resets before wrapping: SuperSuit copies it
        env.reset(seed=0)
    vec = ss.pettingzoo_env_to_vec_env_v1(env)
    return ss.concat_vec_envs_v1(vec, n_copies, num_cpus=0, base_class="stable_baselines3")


@pytest.mark.parametrize("reset_first", [False, True], ids=["fresh", "reset-before-wrapping"])
def test_ppo_through_supersuit_without_a_monitor(reset_first: bool) -> None:
    venv = supersuit_vec_env(2, reset_first)
    assert venv.num_envs == 4  # 2 copies x 2 robots
    model = PPO("MultiInputPolicy", venv, n_steps=32, batch_size=64, n_epochs=1, verbose=0)
    # 3 rollouts of 32 steps cross two episode ends (40 ticks each) in every slot
    model.learn(total_timesteps=3 * 32 * venv.num_envs)
    assert model.num_timesteps == 3 * 32 * venv.num_envs
    # no monitor: SB3 found no info["episode"] of ours to misread
    assert len(model.ep_info_buffer) == 0
    venv.close()


def test_ppo_through_supersuit_with_vecmonitor_counts_the_env_s_episodes() -> None:
    with warnings.catch_warnings():
        # SuperSuit 3.11's ConcatVecEnv has no get_attr, so SB3 cannot read render_mode through
        # it and warns (SuperSuit's defect: the env has render_mode)
        warnings.filterwarnings("ignore", message="The `render_mode` attribute is not defined")
        venv = VecMonitor(supersuit_vec_env(1, reset_first=True))
    model = PPO("MultiInputPolicy", venv, n_steps=50, batch_size=50, n_epochs=1, verbose=0)
    model.learn(total_timesteps=2 * 50 * venv.num_envs)  # 100 ticks: 2 episodes per slot
    episodes = list(model.ep_info_buffer)
    assert len(episodes) == 2 * venv.num_envs
    for ep in episodes:
        assert ep["l"] == motion_episode_steps()  # truncated at the time limit, not cut short
        assert is_robot_return(ep["r"], MAX_CYCLES), ep


def test_ppo_through_the_project_s_adapter() -> None:
    from train.vec_env import OSTVecEnv

    venv = VecMonitor(OSTVecEnv([motion_env, motion_env], seed=3))
    model = PPO("MultiInputPolicy", venv, n_steps=50, batch_size=100, n_epochs=1, seed=3)
    model.learn(total_timesteps=2 * 50 * venv.num_envs)
    episodes = list(model.ep_info_buffer)
    assert len(episodes) == 2 * venv.num_envs
    assert all(ep["l"] == motion_episode_steps() for ep in episodes)
    venv.close()
