"""ost/ObjectSortingModule-v0: one robot learns one module, the others run the script."""

from __future__ import annotations

import warnings
from typing import Any

import gymnasium
import numpy as np
import pytest
import torch
from gymnasium.utils.env_checker import check_env as gymnasium_check_env
from sb3_contrib import MaskablePPO
from stable_baselines3 import PPO
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.env_checker import check_env as sb3_check_env
from stable_baselines3.common.env_util import make_vec_env

import ost_env
from ost_env import ost_v0
from ost_env.single_learner import ObjectSortingModuleEnv

SMALL: dict[str, Any] = {
    "n_robots": 3,
    "n_objects": 4,
    "n_max": 2,
    "area_width": 8.0,
    "area_height": 8.0,
}
# SB3's checker recommends float32 Box actions; motion's velocity is float64 on purpose (a
# policy returning the scripted command replays the scripted episode bit for bit), and PPO
# casts its float32 samples without loss of validity.
FLOAT64_ADVICE = r"Your action space has dtype float64, we recommend using np.float32"


def make(**kwargs: Any) -> Any:
    return gymnasium.make(ost_env.SINGLE_LEARNER_ID, **{**SMALL, **kwargs})


@pytest.fixture(autouse=True)
def _warnings_are_errors() -> Any:
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        yield


@pytest.mark.parametrize("module", ["cooperation", "search", "motion"])
@pytest.mark.parametrize("mode", ["decision", "tick"])
def test_gymnasium_and_sb3_checkers(module: str, mode: str) -> None:
    # both checkers sample the action space unmasked: "noop" maps closed actions to the script
    env = make(module=module, step_mode=mode, illegal_action="noop")
    assert isinstance(env.unwrapped, ObjectSortingModuleEnv)
    gymnasium_check_env(env.unwrapped)
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message=FLOAT64_ADVICE)
        sb3_check_env(make(module=module, step_mode=mode, illegal_action="noop").unwrapped)
    # through make's own wrappers (passive checker, order enforcing) too
    obs, info = env.reset(seed=0)
    assert env.observation_space.contains(obs) and "state" in info


def test_render_rgb_array() -> None:
    env = make(render_mode="rgb_array", illegal_action="noop")
    gymnasium_check_env(env.unwrapped)
    env.reset(seed=0)
    frame = env.render()
    assert frame.dtype == np.uint8 and frame.ndim == 3 and frame.shape[2] == 3
    env.close()


@pytest.mark.parametrize(
    "module,mode",
    [
        ("cooperation", "decision"),
        ("cooperation", "tick"),
        ("search", "decision"),
        ("motion", "decision"),
    ],
)
def test_scripted_answers_replay_the_scripted_episode(module: str, mode: str) -> None:
    """The oracle: the all-scripted multi-agent env on the same seed."""
    env = make(module=module, step_mode=mode).unwrapped
    inner = env.env
    base = ost_v0.parallel_env(**SMALL)
    for seed in (0, 1):
        base.reset(seed=seed)
        while base.agents:
            base.step({a: 0 for a in base.agents})
        expected = base.episode_record()

        obs, _ = env.reset(seed=seed)
        total, steps, decisions = 0.0, 0, 0
        terminated = truncated = False
        while not (terminated or truncated):
            mask = env.action_masks()
            if module != "motion":
                assert (mask == obs["action_mask"].astype(bool)).all()
                if mode == "decision" and steps:  # after the first step, each is a decision
                    assert not mask[0] and mask.sum() >= 1
            decisions += bool(inner.pending())
            obs, reward, terminated, truncated, info = env.step(inner.scripted_action(env.agent))
            assert type(reward) is float and type(terminated) is bool and type(truncated) is bool
            total += reward
            steps += 1
        assert decisions > 0, "robot 0 decided nothing: the test proves nothing"
        if mode == "decision":  # the first step (nothing pending at reset) runs to decision 1
            assert steps == decisions + 1
        assert "episode" not in info and "ost_episode" not in info  # record_in_infos is off
        record = env.episode_record()
        for key in ("learned_modules", "step_mode", "config_digest"):
            record.pop(key), expected.pop(key, None)
        assert record == expected
        assert terminated is expected["completed"] and truncated is not expected["completed"]
        assert total == pytest.approx(expected["delivered"] - expected["ticks"] * 0.001)


def test_seeds_are_the_multi_agent_seeds_and_unseeded_resets_advance() -> None:
    one, two = make().unwrapped, make().unwrapped
    base = ost_v0.parallel_env(**SMALL, learned_modules={"cooperation": [0]})
    obs, _ = one.reset(seed=7)
    base_obs, _ = base.reset(seed=7)
    assert obs["observation"].tobytes() == base_obs["robot_0"]["observation"].tobytes()
    assert one.env.scene() == base.scene()
    two.reset(seed=7)
    scenes = []
    for _ in range(3):
        one.reset()
        two.reset()
        assert one.env.scene() == two.env.scene()  # the same sequence after the same seed
        scenes.append(repr(one.env.scene()))
    assert len(set(scenes)) == 3 and repr(base.scene()) not in scenes


def test_other_robot_and_errors() -> None:
    env = make(robot=2).unwrapped
    assert env.agent == "robot_2"
    assert env.env.config.learned == {"cooperation": frozenset({2})}
    env.reset(seed=0)
    with pytest.raises(ValueError, match="robot_2"):  # closed in the mask: the no-op is
        env.step(int(np.flatnonzero(~env.action_masks())[0]))
    for kwargs, message in (
        ({"module": "flying"}, "module must be one of search, motion, cooperation"),
        ({"robot": 3}, r"robot must be an int in 0..2, got 3"),
        ({"robot": True}, "robot must be an int"),
        ({"learned_modules": ("motion",)}, "learned_modules is set by the single-learner"),
        ({"n_robot": 3}, "n_robot"),
        ({"step_mode": "fast"}, "step_mode"),
        ({"script": "no-such-script"}, "no-such-script"),
    ):
        with pytest.raises(ValueError, match=message):
            make(**kwargs)


class DecisionsSeen(BaseCallback):
    """Counts the steps whose action answered a real decision (not the forced no-op)."""

    def __init__(self) -> None:
        super().__init__()
        self.answered = 0

    def _on_step(self) -> bool:
        actions = np.asarray(self.locals["actions"]).reshape(len(self.locals["infos"]), -1)
        self.answered += int((actions != 0).any(axis=1).sum())
        return True


def test_maskable_ppo_trains_cooperation_a_few_hundred_steps() -> None:
    torch.set_num_threads(1)
    # SB3's make_vec_env wraps each env in its Monitor: the record must not sit in "episode"
    venv = make_vec_env(
        ost_env.SINGLE_LEARNER_ID,
        n_envs=2,
        seed=0,
        env_kwargs={**SMALL, "module": "cooperation", "step_mode": "tick", "max_cycles": 100},
    )
    seen = DecisionsSeen()
    model = MaskablePPO("MultiInputPolicy", venv, n_steps=128, batch_size=64, n_epochs=1, seed=0)
    model.learn(256, callback=seen)  # illegal_action="raise": an unmasked choice would raise
    assert model.num_timesteps == 256
    assert seen.answered > 0, "the policy never answered a decision"
    assert len(model.ep_info_buffer) >= 2 and all("r" in e for e in model.ep_info_buffer)


def test_ppo_trains_motion_a_few_hundred_steps() -> None:
    torch.set_num_threads(1)
    motion = make_vec_env(
        ost_env.SINGLE_LEARNER_ID, n_envs=1, seed=0, env_kwargs={**SMALL, "module": "motion"}
    )
    model = PPO("MultiInputPolicy", motion, n_steps=128, batch_size=64, n_epochs=1, seed=0)
    model.learn(256)
    assert model.num_timesteps == 256
