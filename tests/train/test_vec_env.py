"""train.vec_env.OSTVecEnv against its oracle: the same PettingZoo envs stepped by hand."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest
import torch
from sb3_contrib import MaskablePPO
from stable_baselines3 import PPO
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.vec_env import VecMonitor

from ost_env import ost_v0
from train.vec_env import OSTVecEnv

SMALL: dict[str, Any] = {
    "n_robots": 2,
    "n_objects": 2,
    "n_max": 2,
    "area_width": 8.0,
    "area_height": 8.0,
    "max_cycles": 150,
}
COOPERATION = {**SMALL, "learned_modules": ("cooperation",), "step_mode": "decision"}
SEARCH = {**SMALL, "learned_modules": ("search", "cooperation"), "step_mode": "decision"}
SHORT = {**COOPERATION, "max_cycles": 50}
"""Episodes of at most 50 ticks: many resets in few steps."""
MOTION = {**SMALL, "learned_modules": ("motion",), "step_mode": "decision", "max_cycles": 40}


def masked_actions(rng: np.random.Generator, masks: np.ndarray) -> np.ndarray:
    return np.array([rng.choice(np.flatnonzero(m)) for m in masks], dtype=np.int64)


def run(venv: OSTVecEnv, steps: int, seed: int) -> list[bytes]:
    """Bytes of every step's observations, rewards, dones and infos of interest."""
    rng = np.random.default_rng(seed)
    out = [_obs_bytes(venv.reset())]
    for _ in range(steps):
        obs, rewards, dones, _infos = venv.step(masked_actions(rng, venv.action_masks()))
        seeds = [s.env.seed_used for s in venv.slots]
        out.append(_obs_bytes(obs) + rewards.tobytes() + dones.tobytes() + repr(seeds).encode())
    return out


def _obs_bytes(obs: dict[str, np.ndarray]) -> bytes:
    return b"".join(obs[k].tobytes() for k in sorted(obs))


@pytest.mark.parametrize("config", [COOPERATION, SEARCH], ids=["cooperation", "search"])
def test_every_slot_matches_its_robot_in_a_hand_stepped_env(config):
    """Observations, masks, rewards, dones, truncation, terminal observations and the reset
    seeds of two envs x two robots, step by step, against two envs stepped directly."""
    n_envs, seed, n = 2, 11, SMALL["n_robots"]
    venv = OSTVecEnv.from_config(n_envs, seed=seed, **config)
    assert venv.num_envs == n_envs * n
    oracle = [ost_v0.parallel_env(**config) for _ in range(n_envs)]
    episode = [0] * n_envs
    obs = venv.reset()
    expected = [env.reset(seed=seed + e)[0] for e, env in enumerate(oracle)]
    rng = np.random.default_rng(0)
    ended = {"terminated": 0, "truncated": 0}
    for _ in range(30):
        masks = venv.action_masks()
        assert masks.dtype == bool and masks.shape == (venv.num_envs, venv.action_space.n)
        for e, env in enumerate(oracle):
            for j, a in enumerate(env.possible_agents):
                s = e * n + j
                assert (masks[s] == env.action_mask(a).astype(bool)).all()
                for key in ("observation", "action_mask"):
                    assert obs[key][s].tobytes() == expected[e][a][key].tobytes(), (s, key)
        actions = masked_actions(rng, masks)
        obs, rewards, dones, infos = venv.step(actions)
        for e, env in enumerate(oracle):
            step = {a: int(actions[e * n + j]) for j, a in enumerate(env.possible_agents)}
            expected[e], rews, terms, truncs, _ = env.step(step)
            slots = range(e * n, e * n + n)
            assert [rewards[s] for s in slots] == [np.float32(rews[a]) for a in rews]
            assert len({rews[a] for a in rews}) == 1  # the team reward, the same for every slot
            if env.agents:
                assert not dones[e * n : e * n + n].any()
                continue
            assert dones[e * n : e * n + n].all()
            for j, a in enumerate(env.possible_agents):
                info = infos[e * n + j]
                assert "episode" not in info  # SB3's monitors own that key
                assert info["ost_episode"] == env.episode_record()
                assert info["TimeLimit.truncated"] is (truncs[a] and not terms[a])
                for key, value in expected[e][a].items():
                    assert info["terminal_observation"][key].tobytes() == value.tobytes()
            ended["truncated" if truncs[env.possible_agents[0]] else "terminated"] += 1
            episode[e] += 1
            expected[e] = env.reset(seed=seed + e + episode[e] * n_envs)[0]
    assert ended["terminated"] >= 1 and ended["truncated"] >= 1, ended


def test_same_seed_same_trajectory_and_no_two_episodes_share_a_seed():
    one = run(OSTVecEnv.from_config(2, seed=5, **SHORT), 20, seed=1)
    two = run(OSTVecEnv.from_config(2, seed=5, **SHORT), 20, seed=1)
    assert one == two
    other = run(OSTVecEnv.from_config(2, seed=6, **SHORT), 20, seed=1)
    assert other != one

    venv = OSTVecEnv.from_config(3, **SHORT)
    assert list(venv.seed(20)) == [20, 20, 21, 21, 22, 22]  # per slot: its env's seed
    venv.reset()
    scenes = [env.scene() for env in venv.envs]
    assert len({repr(s) for s in scenes}) == 3, "the copies must not play the same episode"
    used = [[env.seed_used] for env in venv.envs]
    rng = np.random.default_rng(2)
    for _ in range(30):
        _, _, dones, _ = venv.step(masked_actions(rng, venv.action_masks()))
        for e, env in enumerate(venv.envs):
            if dones[e * 2]:
                used[e].append(env.seed_used)
    for e, seeds in enumerate(used):  # env e's k-th episode: 20 + e + 3 k
        assert seeds == [20 + e + 3 * k for k in range(len(seeds))]
    assert sum(len(seeds) for seeds in used) > 6

    reseeded = OSTVecEnv.from_config(3, **COOPERATION)
    reseeded.seed(20)
    assert _obs_bytes(reseeded.reset()) == _obs_bytes(
        OSTVecEnv.from_config(3, 20, **COOPERATION).reset()
    )


def test_unseeded_copies_differ():
    venv = OSTVecEnv.from_config(2, **COOPERATION)
    venv.reset()
    assert repr(venv.envs[0].scene()) != repr(venv.envs[1].scene())


def test_vec_monitor_reports_the_team_return_and_keeps_the_record():
    venv = OSTVecEnv.from_config(1, seed=3, **COOPERATION)
    monitor = VecMonitor(venv)
    monitor.reset()
    rng = np.random.default_rng(0)
    total = 0.0
    while True:
        _, rewards, dones, infos = monitor.step(masked_actions(rng, venv.action_masks()))
        total += float(rewards[0])
        if dones.any():
            break
    for info in infos:
        assert info["episode"]["r"] == pytest.approx(total, abs=1e-5)
        record = info["ost_episode"]
        assert info["episode"]["r"] == pytest.approx(
            record["delivered"] - record["ticks"] * 0.001, abs=1e-5
        )


def test_motion_slots_take_velocities():
    venv = OSTVecEnv.from_config(2, seed=0, **MOTION)
    obs = venv.reset()
    assert set(obs) == {"observation"}  # motion alone has nothing to mask
    assert venv.action_space.shape == (2,)
    rng = np.random.default_rng(0)
    dones_seen = 0
    for _ in range(60):
        actions = rng.uniform(-1, 1, (venv.num_envs, 2)).astype(np.float32)
        _, _, dones, infos = venv.step(actions)
        dones_seen += int(dones.sum())
    assert dones_seen >= venv.num_envs  # max_cycles=40: every env was truncated at least once
    assert all(i["TimeLimit.truncated"] for i in infos if "terminal_observation" in i)


def test_bad_actions_raise_before_any_env_moves():
    venv = OSTVecEnv.from_config(2, seed=0, **COOPERATION)
    venv.reset()
    ticks = [env.tick for env in venv.envs]
    masks = venv.action_masks()
    closed = masks.copy()
    bad = np.zeros(venv.num_envs, dtype=np.int64)
    slot = venv.num_envs - 1  # the last env's robot: the first env must not have stepped
    bad[slot] = int(np.flatnonzero(~closed[slot])[0])
    with pytest.raises(ValueError, match=f"slot {slot} \\(robot_1 of env 1\\) is not open"):
        venv.step(bad)
    with pytest.raises(ValueError, match="4 integers"):
        venv.step(np.zeros(3, dtype=np.int64))
    with pytest.raises(ValueError, match="4 integers"):
        venv.step(np.zeros(4, dtype=np.float32))
    assert [env.tick for env in venv.envs] == ticks
    venv.step(masked_actions(np.random.default_rng(0), masks))  # still usable

    motion = OSTVecEnv.from_config(1, seed=0, **MOTION)
    motion.reset()
    for actions in (np.full((2, 2), 1.5), np.full((2, 2), np.nan), np.zeros((2, 3))):
        with pytest.raises(ValueError, match="floats of shape"):
            motion.step(actions)
    with pytest.raises(ValueError, match="seed must be"):
        motion.seed(-1)
    with pytest.raises(ValueError, match="n_envs"):
        OSTVecEnv.from_config(0, **COOPERATION)
    with pytest.raises(ValueError, match="Discrete or Box"):
        OSTVecEnv.from_config(1, **{**SMALL, "learned_modules": ("motion", "cooperation")})
    with pytest.raises(ValueError, match="same robots and spaces"):
        OSTVecEnv(
            [
                lambda: ost_v0.parallel_env(**COOPERATION),
                lambda: ost_v0.parallel_env(**{**COOPERATION, "n_robots": 3}),
            ]
        )


def test_attributes_and_methods_as_sb3_expects():
    venv = OSTVecEnv.from_config(2, seed=0, **COOPERATION)
    venv.reset()
    assert venv.get_attr("agent") == ["robot_0", "robot_1", "robot_0", "robot_1"]
    assert venv.get_attr("seed_used", indices=[1, 2]) == [0, 1]
    assert venv.has_attr("action_masks") and not venv.has_attr("no_such_thing")
    masks = venv.env_method("action_masks")
    assert (np.stack(masks) == venv.action_masks()).all()
    states = venv.env_method("state", indices=[0, 1, 3])
    assert states[0] is states[1]  # an env's method runs once for its slots
    assert (states[2] == venv.envs[1].state()).all()
    venv.set_attr("time_phases", True, indices=[2])
    assert [env.time_phases for env in venv.envs] == [False, True]
    assert venv.env_is_wrapped(VecMonitor) == [False] * 4
    assert venv.render_mode is None
    with pytest.raises(AttributeError):
        venv.get_attr("no_such_thing")


class DecisionsAnswered(BaseCallback):
    """Counts the slot-steps whose action answered a pending decision (not the forced no-op)."""

    def __init__(self) -> None:
        super().__init__()
        self.answered = 0

    def _on_step(self) -> bool:
        self.answered += int((np.asarray(self.locals["actions"]) != 0).sum())
        return True


@pytest.mark.parametrize("learned", ["cooperation", "search"])
def test_maskable_ppo_trains_a_discrete_module_a_few_hundred_steps(learned):
    torch.set_num_threads(1)
    venv = VecMonitor(OSTVecEnv.from_config(2, **{**SHORT, "learned_modules": (learned,)}))
    seen = DecisionsAnswered()
    model = MaskablePPO("MultiInputPolicy", venv, n_steps=64, batch_size=64, n_epochs=1, seed=4)
    model.learn(256, callback=seen)  # illegal_action="raise": a closed choice would raise
    assert model.num_timesteps == 256 and seen.answered > 0
    assert model.ep_info_buffer and all("r" in e for e in model.ep_info_buffer)


def test_ppo_trains_motion_and_the_same_seed_gives_the_same_policy():
    """PPO(seed=...) seeds the adapter (SuperSuit's crashes): two runs, identical weights."""
    torch.set_num_threads(1)
    weights = []
    for _ in range(2):
        venv = VecMonitor(OSTVecEnv.from_config(1, **MOTION))
        model = PPO("MultiInputPolicy", venv, n_steps=64, batch_size=64, n_epochs=1, seed=3)
        model.learn(256)
        assert model.num_timesteps == 256
        assert [e.seed_used for e in venv.unwrapped.envs] != [None]
        weights.append(model.policy.state_dict())
    assert all(torch.equal(weights[0][k], weights[1][k]) for k in weights[0])


def test_images_one_per_slot_rendered_once_per_env():
    venv = OSTVecEnv.from_config(1, seed=0, render_mode="rgb_array", **COOPERATION)
    venv.reset()
    images = venv.get_images()
    assert len(images) == 2 and images[0] is images[1]
    assert images[0].dtype == np.uint8 and images[0].shape[2] == 3
    height, width, _ = images[0].shape
    assert venv.render_mode == "rgb_array"
    assert venv.render().shape == (2 * height, width, 3)  # SB3 tiles the two slots' images
    venv.close()
