"""RLlib (new API stack) through its own ``ParallelPettingZooEnv``: one PPO iteration, every
robot mapped to one shared policy. RLlib pins gymnasium==1.2.2, so this runs in its own venv
(.ci/clients)."""

from __future__ import annotations

import pytest
from client_scenes import require

require("ray.rllib")

import ray  # noqa: E402
from client_scenes import MAX_CYCLES, motion_env, motion_episode_steps  # noqa: E402
from ray.rllib.algorithms.ppo import PPOConfig  # noqa: E402
from ray.rllib.connectors.env_to_module import FlattenObservations  # noqa: E402
from ray.rllib.env.wrappers.pettingzoo_env import ParallelPettingZooEnv  # noqa: E402
from ray.tune.registry import register_env  # noqa: E402

pytestmark = pytest.mark.clients


def test_one_ppo_iteration_over_every_robot() -> None:
    ray.init(num_cpus=1, include_dashboard=False, log_to_driver=False)
    try:
        register_env("ost-motion", lambda _config: ParallelPettingZooEnv(motion_env()))
        config = (
            PPOConfig()
            .environment("ost-motion")
            .multi_agent(policies={"shared"}, policy_mapping_fn=lambda aid, *a, **k: "shared")
            .env_runners(
                num_env_runners=0,
                env_to_module_connector=lambda env, spaces, device: FlattenObservations(
                    multi_agent=True
                ),
            )
            .training(
                train_batch_size_per_learner=4 * MAX_CYCLES,
                minibatch_size=MAX_CYCLES,
                num_epochs=1,
            )
            .debugging(seed=0)
        )
        algo = config.build_algo()
        result = algo.train()
        algo.stop()
    finally:
        ray.shutdown()
    runners = result["env_runners"]
    # a batch of 4 * MAX_CYCLES steps spans at least 2 episodes
    assert runners["num_episodes"] >= 2, runners
    assert runners["episode_len_mean"] == motion_episode_steps()  # env steps of one episode
    learner = result["learners"]["shared"]
    assert learner["num_module_steps_trained"] > 0, learner
