"""Tianshou 2.x through its own ``PettingZooEnv`` (the AEC form): a collector, then one epoch
of its off-policy trainer with a masked DQN learner per robot (learned cooperation, whose
action mask Tianshou reads from the observation)."""

from __future__ import annotations

import numpy as np
import pytest
from client_scenes import require

require("tianshou")
torch = require("torch")

from client_scenes import COOPERATION, MAX_CYCLES, is_robot_return  # noqa: E402
from tianshou.algorithm import DQN, MultiAgentOffPolicyAlgorithm  # noqa: E402
from tianshou.algorithm.modelfree.dqn import DiscreteQLearningPolicy  # noqa: E402
from tianshou.algorithm.optim import AdamOptimizerFactory  # noqa: E402
from tianshou.data import Collector, CollectStats, VectorReplayBuffer  # noqa: E402
from tianshou.env import DummyVectorEnv  # noqa: E402
from tianshou.env.pettingzoo_env import PettingZooEnv  # noqa: E402
from tianshou.trainer import OffPolicyTrainerParams  # noqa: E402
from tianshou.utils.net.common import Net  # noqa: E402

from ost_env import ost_v0  # noqa: E402

pytestmark = pytest.mark.clients


def make_env() -> PettingZooEnv:
    return PettingZooEnv(ost_v0.env(**COOPERATION))


def learners(env: PettingZooEnv) -> MultiAgentOffPolicyAlgorithm:
    obs_shape = env.observation_space["observation"].shape
    algorithms = []
    for _ in env.agents:
        net = Net(state_shape=obs_shape, action_shape=int(env.action_space.n), hidden_sizes=[32])
        policy = DiscreteQLearningPolicy(
            model=net, action_space=env.action_space, eps_training=0.3, eps_inference=0.0
        )
        algorithms.append(DQN(policy=policy, optim=AdamOptimizerFactory(lr=1e-3)))
    return MultiAgentOffPolicyAlgorithm(algorithms=algorithms, env=env)


def test_collector_and_one_training_epoch() -> None:
    torch.manual_seed(0)
    train_envs = DummyVectorEnv([make_env, make_env])
    test_envs = DummyVectorEnv([make_env])
    train_envs.seed(0)
    test_envs.seed(1)
    algorithm = learners(make_env())
    buffer = VectorReplayBuffer(2000, len(train_envs))
    train_collector = Collector[CollectStats](algorithm, train_envs, buffer, exploration_noise=True)
    train_collector.reset()
    # the AEC form: one robot acts per env step, so an episode is n_robots * MAX_CYCLES steps
    steps_per_episode = COOPERATION["n_robots"] * MAX_CYCLES
    stats = train_collector.collect(n_episode=2)
    assert stats.n_collected_episodes == 2
    # the time limit ends every episode: each robot has a turn per tick, and one more per
    # learned decision (the step that answers it), so never fewer than n_robots * MAX_CYCLES
    assert all(length >= steps_per_episode for length in stats.lens), stats.lens
    team_returns = np.asarray(stats.returns).reshape(2, -1).sum(axis=1)
    assert all(is_robot_return(r, steps_per_episode) for r in team_returns), stats.returns
    # every stored step holds only numbers: the info Tianshou keeps in its buffer
    assert not np.isnan(buffer.rew[: len(buffer)]).any()
    result = algorithm.run_training(
        OffPolicyTrainerParams(
            training_collector=train_collector,
            test_collector=Collector[CollectStats](algorithm, test_envs),
            max_epochs=1,
            epoch_num_steps=steps_per_episode,
            collection_step_num_env_steps=steps_per_episode // 4,
            test_step_num_episodes=1,
            batch_size=32,
            update_step_num_gradient_steps_per_sample=0.1,
            multi_agent_return_reduction=lambda rews: rews.sum(axis=-1),
            show_progress=False,
            verbose=False,
        )
    )
    assert result.train_step >= steps_per_episode  # the epoch collected its steps
    assert result.update_step > 0  # and the learners took gradient steps on them
    assert result.test_episode >= 1  # the test collector ran whole episodes
    # the team's return over one episode: every robot pays the tick cost of each of its ticks
    # and earns whole delivery rewards
    assert is_robot_return(result.best_reward, COOPERATION["n_robots"] * MAX_CYCLES)
