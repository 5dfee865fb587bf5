"""Infos every client accepts: numbers only, the same keys on every step from ``reset()`` on,
never ``None``; the state and the last rule as indices into the env's name tables."""

from __future__ import annotations

import numbers

import pytest

from ost_env import ost_v0

KEYS = {"state", "last_rule", "ticks", "decision", "delivered", "delivery_reward", "tick_cost"}


def _check_numeric(info: dict[str, object]) -> None:
    assert set(info) == KEYS, sorted(info)
    for key, value in info.items():
        # bool is a Number too, but TorchRL / Tianshou want ints and floats
        assert isinstance(value, numbers.Real) and not isinstance(value, bool), (key, value)


@pytest.mark.parametrize(
    "config",
    [
        {"n_robots": 2, "n_objects": 2, "n_max": 2, "area_width": 8.0, "area_height": 8.0},
        {
            "n_robots": 3,
            "n_objects": 3,
            "n_max": 2,
            "area_width": 8.0,
            "area_height": 8.0,
            "learned_modules": ("cooperation",),
            "step_mode": "decision",
        },
    ],
    ids=["scripted", "learned-cooperation"],
)
def test_infos_are_numeric_with_fixed_keys_every_step(config: dict[str, object]) -> None:
    env = ost_v0.parallel_env(**config)
    _, infos = env.reset(seed=3)
    states = env.state_names
    fired: set[str] = set()
    for info in infos.values():
        _check_numeric(info)
        assert info["last_rule"] == -1 and info["ticks"] == 0
    while env.agents:
        agents = list(env.agents)
        actions = {a: env.scripted_action(a) for a in agents}
        _, rewards, _, _, infos = env.step(actions)
        assert list(infos) == agents
        for i, a in enumerate(agents):
            info = infos[a]
            _check_numeric(info)
            robot = env.robots[i]
            # the indices name the robot's real state and last rule
            assert states[info["state"]] == robot.state.name
            rule = robot.last_rule
            assert info["last_rule"] == (-1 if rule is None else env.rule_labels.index(rule.label))
            if rule is not None:
                fired.add(env.rule_labels[info["last_rule"]])
            cost = info["delivery_reward"] + info["tick_cost"]
            assert cost == pytest.approx(rewards[a])
    assert len(fired) >= 3, fired  # the episode ran rules: the indices were exercised


def test_record_in_infos_puts_the_record_in_the_last_step_only() -> None:
    env = ost_v0.parallel_env(n_robots=2, n_objects=1, n_max=1, record_in_infos=True)
    plain = ost_v0.parallel_env(n_robots=2, n_objects=1, n_max=1)
    assert env.config.digest() == plain.config.digest()  # it does not change the episode
    env.reset(seed=0)
    while env.agents:
        *_, infos = env.step({a: 0 for a in env.agents})
        if env.agents:
            assert all("ost_episode" not in info for info in infos.values())
    for info in infos.values():
        assert info["ost_episode"] == env.episode_record() and "episode" not in info
        assert set(info) == KEYS | {"ost_episode"}


def test_name_tables_cover_every_state_and_rule_of_the_script() -> None:
    env = ost_v0.parallel_env()
    protocol = env.script.default
    assert set(env.state_names) == {s.name for s in protocol.states}
    assert set(env.rule_labels) == {r.label for r in protocol.rules}
    assert len(env.rule_labels) == len(set(env.rule_labels))
