"""Reproducibility: same seed + same actions -> bit-identical trajectories, and no global RNG.

A trajectory is hashed step by step with sha256 over every observation's bytes, every reward,
termination and truncation, and the ``state`` / ``last_rule`` of every robot's infos.
"""

from __future__ import annotations

import hashlib
import os
import random
import subprocess
import sys
from pathlib import Path
from typing import Any

import numpy as np

from ost_env import ost_v0

TICKS = 600
CONFIG: dict[str, Any] = {}
"""The default scenario."""


def _feed(h: Any, observations: dict[str, Any], infos: dict[str, dict[str, Any]]) -> None:
    for a in sorted(observations):
        h.update(a.encode())
        h.update(observations[a].tobytes())
    for a in sorted(infos):
        h.update(f"{a}:{infos[a]['state']}:{infos[a]['last_rule']}".encode())


def trajectory_hash(seed: int, ticks: int = TICKS, env: Any = None, **config: Any) -> str:
    """sha256 of ``ticks`` steps (across episodes if one ends early) from ``reset(seed)``."""
    env = env if env is not None else ost_v0.parallel_env(**{**CONFIG, **config})
    h = hashlib.sha256()
    observations, infos = env.reset(seed=seed)
    _feed(h, observations, infos)
    episode = 0
    for _ in range(ticks):
        if not env.agents:
            episode += 1
            observations, infos = env.reset(seed=seed + 1000 * episode)
            _feed(h, observations, infos)
        actions = {a: 0 for a in env.agents}
        observations, rewards, terminations, truncations, infos = env.step(actions)
        _feed(h, observations, infos)
        for a in sorted(rewards):
            h.update(f"{a}:{rewards[a]!r}:{terminations[a]}:{truncations[a]}".encode())
    return h.hexdigest()


def test_same_seed_same_trajectory_in_process() -> None:
    first = trajectory_hash(0)
    second = trajectory_hash(0)
    assert first == second


def test_same_instance_reset_replays_the_trajectory() -> None:
    env = ost_v0.parallel_env(**CONFIG)
    first = trajectory_hash(7, ticks=300, env=env)
    env.step({a: 0 for a in env.agents})  # leave the instance mid-episode
    second = trajectory_hash(7, ticks=300, env=env)
    assert first == second == trajectory_hash(7, ticks=300)


def test_same_seed_same_trajectory_in_subprocess() -> None:
    """Other processes, with other string-hash seeds (set and dict order of str keys)."""
    code = (
        "import sys; sys.path.insert(0, sys.argv[1]);"
        "from test_determinism import trajectory_hash; print(trajectory_hash(0))"
    )
    expected = trajectory_hash(0)
    for hash_seed in ("1", "2"):
        result = subprocess.run(
            [sys.executable, "-c", code, str(Path(__file__).resolve().parent)],
            capture_output=True,
            text=True,
            timeout=120,
            check=False,
            env={**os.environ, "PYTHONHASHSEED": hash_seed},
        )
        assert result.returncode == 0, result.stderr
        assert result.stdout.strip() == expected, hash_seed


def test_a_full_episode_is_reproducible_to_its_end() -> None:
    def run() -> tuple[str, dict[str, Any]]:
        env = ost_v0.parallel_env(n_robots=2, n_max=2, n_objects=3, max_cycles=3000)
        h = hashlib.sha256()
        observations, infos = env.reset(seed=11)
        _feed(h, observations, infos)
        while env.agents:
            observations, rewards, terminations, truncations, infos = env.step(
                {a: 0 for a in env.agents}
            )
            _feed(h, observations, infos)
            h.update(repr((rewards, terminations, truncations)).encode())
        return h.hexdigest(), env.episode_record()

    (h1, record1), (h2, record2) = run(), run()
    assert h1 == h2
    assert record1 == record2


def test_different_seeds_differ() -> None:
    hashes = {trajectory_hash(seed, ticks=100) for seed in (0, 1, 2)}
    assert len(hashes) == 3


def test_different_seeds_place_different_objects() -> None:
    env = ost_v0.parallel_env(**CONFIG)
    env.reset(seed=0)
    a = env.world.object_positions.copy()
    env.reset(seed=1)
    b = env.world.object_positions.copy()
    assert not np.array_equal(a, b)


def _np_state_equal(a: Any, b: Any) -> bool:
    return a[0] == b[0] and np.array_equal(a[1], b[1]) and tuple(a[2:]) == tuple(b[2:])


def test_no_global_rng_is_touched() -> None:
    np.random.seed(123)
    random.seed(456)
    np_before = np.random.get_state()
    py_before = random.getstate()
    env = ost_v0.parallel_env(**CONFIG)
    env.reset(seed=3)
    for _ in range(200):
        env.step({a: 0 for a in env.agents})
    env.reset()  # an unseeded reset must not draw from the global RNGs either
    env.step({a: 0 for a in env.agents})
    env.state()
    assert _np_state_equal(np.random.get_state(), np_before)
    assert random.getstate() == py_before


def test_global_rng_seeds_do_not_change_the_trajectory() -> None:
    np.random.seed(1)
    random.seed(1)
    first = trajectory_hash(5, ticks=200)
    np.random.seed(2)
    random.seed(2)
    np.random.random(17)  # move the global streams on as well
    random.random()
    second = trajectory_hash(5, ticks=200)
    assert first == second


def _episodes(env: Any, seeds: list[int | None]) -> list[tuple[int | None, str]]:
    """The seed and scene of each reset in turn (``None``: an unseeded reset)."""
    out = []
    for seed in seeds:
        env.reset(seed=seed)
        out.append((env.seed_used, repr(env.scene())))
    return out


def test_seeding_once_then_resetting_replays_the_same_episodes() -> None:
    """As in Gymnasium: a seed restarts the stream of episode seeds and an unseeded reset takes
    its next one, so a client that seeds once and resets after (TorchRL, SuperSuit, RLlib)
    plays the same episodes in every run; a fresh draw of entropy per reset did not."""
    order: list[int | None] = [5, None, None, None]
    first = _episodes(ost_v0.parallel_env(**CONFIG), order)
    second = _episodes(ost_v0.parallel_env(**CONFIG), order)
    assert first == second
    assert len({scene for _, scene in first}) == 4  # each reset a new episode
    assert first[0][0] == 5
    # a seed restarts the stream wherever it stood
    env = ost_v0.parallel_env(**CONFIG)
    assert _episodes(env, [9, None, 5, None, None])[2:] == first[:3]
    # the stream is the env's own: another seed, other episodes
    assert _episodes(ost_v0.parallel_env(**CONFIG), [6, None])[1] != first[1]
