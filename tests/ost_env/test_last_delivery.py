"""The episode's end shows the state after its last delivery (issue 9: the last GIF frame showed
robots still CARRYING after "delivered 8/8"). The robots that delivered the last object notice
it (C-delivered: release) in the tick that completed the episode; before, that waited for a
next tick that never came."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from PIL import Image

from ost_env import ost_v0
from ost_env.gif import record_episode
from ost_env.render import Renderer, state_colour
from ost_env.world import DELIVERED

# explicit scenes that end fast: a group of two delivers last, a lone robot delivers last
PAIR = {"n_robots": 2, "objects": [((3.0, 4.0), (6.0, 16.0), 2)]}
SINGLE = {"n_robots": 2, "objects": [((3.0, 3.0), (8.0, 8.0), 1)]}
AFTER_DELIVERY = {"RETURNING", "I-RETURNING"}  # X6 / X7 of ost-base.ost


@pytest.fixture(autouse=True)
def headless(monkeypatch: pytest.MonkeyPatch) -> Iterator[None]:
    monkeypatch.setenv("SDL_VIDEODRIVER", "dummy")
    yield


def _play(env: Any, seed: int) -> tuple[list[int], list[str]]:
    """Play to the end; return who held the last-delivered object on the last tick, and the
    states every robot ended in."""
    env.reset(seed=seed)
    holders: list[int] = []
    while env.agents:
        before = [env.world.holding(r) for r in range(env.config.n_robots)]
        delivered = env.delivered
        env.step({a: 0 for a in env.agents})
        if env.delivered > delivered:
            status = env.world.object_status
            holders = [r for r, j in enumerate(before) if j is not None and status[j] == DELIVERED]
    return holders, [r.state.name for r in env.robots]


@pytest.mark.parametrize(
    ("config", "seed"), [(PAIR, 0), (SINGLE, 0), ({}, 0)], ids=["pair", "single", "default"]
)
def test_no_robot_still_carries_when_everything_is_delivered(config: dict[str, Any], seed: int):
    env = ost_v0.parallel_env(**config)
    holders, states = _play(env, seed)
    record = env.episode_record()
    assert record["completed"] and record["delivered"] == record["n_objects"]
    n_last = 2 if config is PAIR else 1 if config is SINGLE else len(holders)
    assert len(holders) == n_last >= 1, holders  # the robots that held the last object
    assert "CARRYING" not in states, states
    for r in holders:
        assert states[r] in AFTER_DELIVERY, (r, states)
        assert env.world.holding(r) is None, r  # released, as X6 / X7 say


def test_the_gif_s_last_frame_shows_no_robot_carrying(tmp_path: Path) -> None:
    env = ost_v0.parallel_env(render_mode="rgb_array", **PAIR)
    record = record_episode(env, tmp_path / "episode.gif", seed=0, every=10)
    assert record["completed"]
    with Image.open(tmp_path / "episode.gif") as gif:
        gif.seek(gif.n_frames - 1)
        frame = np.asarray(gif.convert("RGB")).astype(int)
    geometry = Renderer("rgb_array", env.config)
    carrying = np.array(state_colour("CARRYING"))
    for robot, agent in enumerate(env.robots):
        c, r = geometry.world_to_pixel(*map(float, env.world.robot_positions[robot]))
        shown = frame[r, c]
        own = np.array(state_colour(agent.state.name))
        # the palette is quantised: the robot's disc is nearest its own state's colour
        assert np.abs(shown - own).sum() < np.abs(shown - carrying).sum(), (robot, shown)
        assert agent.state.name != "CARRYING"
    env.close()
