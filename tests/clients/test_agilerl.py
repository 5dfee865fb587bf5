"""AgileRL: a few IPPO steps on its own vectorised PettingZoo env (``AsyncPettingZooVecEnv``,
one subprocess per env copy), learned motion (a Box action on every tick). AgileRL pins
PettingZoo < 1.27 and pymunk < 7.4, so this runs in its own venv (.ci/clients)."""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from client_scenes import require

torch = require("torch")
# importing AgileRL warns of deprecations in AgileRL (MakeEvolvable) and in what it imports
# (opentelemetry, through wandb): their notices, not ours, and only while it is imported
with warnings.catch_warnings():
    warnings.simplefilter("ignore", DeprecationWarning)
    require("agilerl")
    from agilerl.algorithms.ippo import IPPO
    from agilerl.vector.pz_async_vec_env import AsyncPettingZooVecEnv
from client_scenes import MAX_CYCLES, motion_env  # noqa: E402

pytestmark = pytest.mark.clients


def test_a_few_ippo_steps() -> None:
    torch.manual_seed(0)
    n_envs = 2
    env = AsyncPettingZooVecEnv([motion_env for _ in range(n_envs)])
    try:
        agent_ids = list(env.possible_agents)
        agent = IPPO(
            observation_spaces=[env.single_observation_space(a) for a in agent_ids],
            action_spaces=[env.single_action_space(a) for a in agent_ids],
            agent_ids=agent_ids,
            learn_step=MAX_CYCLES,
            batch_size=MAX_CYCLES,
            update_epochs=1,
        )
        obs, info = env.reset(seed=0)
        keys = ("states", "actions", "log_probs", "rewards", "dones", "values")
        buf: dict[str, dict[str, list]] = {k: {a: [] for a in agent_ids} for k in keys}
        done = {a: np.zeros(n_envs) for a in agent_ids}
        ticks = MAX_CYCLES + 5  # crosses the end of every env's first episode
        for _ in range(ticks):
            action, log_prob, _entropy, value = agent.get_action(obs=obs, infos=info)
            clipped = {a: np.clip(action[a], -1.0, 1.0) for a in action}
            next_obs, reward, termination, truncation, info = env.step(clipped)
            for a in obs:
                for k, v in zip(
                    keys,
                    (obs[a], action[a], log_prob[a], reward[a], done[a], value[a]),
                    strict=True,
                ):
                    buf[k][a].append(v)
            done = {
                a: np.logical_or(termination[a], truncation[a]).astype(float) for a in agent_ids
            }
            obs = next_obs
            if done["robot_0"].any():
                # every env truncates at the time limit, on the same tick, all robots together
                assert all(truncation[a].all() for a in agent_ids)
                assert not any(termination[a].any() for a in agent_ids)
        # AgileRL groups robot_0, robot_1 under one shared actor, "robot"
        actor = next(iter(agent.actors.values()))
        before = [p.detach().clone() for p in actor.parameters()]
        losses = agent.learn((*(buf[k] for k in keys), next_obs, done))
        after = list(actor.parameters())
    finally:
        env.close()
    assert len(losses) >= 1
    assert all(np.isfinite(v) for v in losses.values())
    assert any(
        not torch.equal(b, a) for b, a in zip(before, after, strict=True)
    )  # it learned something
