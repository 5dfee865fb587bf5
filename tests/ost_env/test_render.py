"""The pygame renderer, the GIF / PNG writers and PettingZoo's render test."""

from __future__ import annotations

import math
import subprocess
import sys
import warnings
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from PIL import Image

from ost_env import ost_v0
from ost_env.gif import record_episode, save_frame
from ost_env.render import Renderer, state_colour

SMALL = {"n_robots": 2, "n_max": 2, "n_objects": 2, "max_cycles": 300}


@pytest.fixture(autouse=True)
def headless(monkeypatch: pytest.MonkeyPatch) -> Iterator[None]:
    """No screen is needed: SDL draws "human" windows into a dummy video driver."""
    monkeypatch.setenv("SDL_VIDEODRIVER", "dummy")
    yield


def noop(env: Any) -> dict[str, int]:
    return {a: 0 for a in env.agents}


def run_to(env: Any, tick: int) -> None:
    while env.agents and env.tick < tick:
        env.step(noop(env))


def test_import_does_not_load_pygame() -> None:
    code = "import sys, ost_env.render, ost_env.gif; print('pygame' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"


def test_rgb_array_frame_and_change() -> None:
    env = ost_v0.parallel_env(render_mode="rgb_array")
    env.reset(seed=0)
    first = env.render()
    assert isinstance(first, np.ndarray)
    assert first.dtype == np.uint8 and first.ndim == 3 and first.shape[2] == 3
    assert first.flags.c_contiguous
    # 20 x 20 m at 30 px/m, plus the header above and the legend to the right.
    assert first.shape[0] >= 600 and first.shape[1] >= 600 + 150
    run_to(env, 50)
    later = env.render()
    assert later is not None and later.shape == first.shape
    assert (later != first).any(axis=2).sum() > 100
    env.close()


def test_robot_pixels_have_their_state_colour() -> None:
    env = ost_v0.parallel_env(render_mode="rgb_array", **SMALL)
    env.reset(seed=3)
    geometry = Renderer("rgb_array", env.config)
    checked: set[str] = set()
    while env.agents:
        if env.tick % 10 == 0:
            frame = env.render()
            assert frame is not None
            pos = env.world.robot_positions
            px = [geometry.world_to_pixel(float(x), float(y)) for x, y in pos]
            for i, (c, r) in enumerate(px):
                crowded = any(
                    math.dist((c, r), other) < 3 * geometry.robot_px + 20
                    for j, other in enumerate(px)
                    if j != i
                )
                if crowded:
                    continue
                name = env.robots[i].state.name
                assert tuple(frame[r, c]) == state_colour(name), (env.tick, i, name)
                checked.add(name)
        env.step(noop(env))
    assert "SEARCHING" in checked and len(checked) >= 2
    env.close()


def test_human_mode_headless_returns_none() -> None:
    import pygame

    env = ost_v0.parallel_env(render_mode="human", **SMALL)
    env.reset(seed=0)  # renders, and opens the (dummy) window
    assert pygame.display.get_init() and pygame.display.get_surface() is not None
    for _ in range(3):
        env.step(noop(env))
    assert env.render() is None
    env.close()
    assert not pygame.display.get_init()


def test_render_without_mode_warns_and_bad_mode_is_rejected() -> None:
    env = ost_v0.parallel_env(**SMALL)
    env.reset(seed=0)
    with pytest.warns(UserWarning, match="render_mode"):
        assert env.render() is None
    with pytest.raises(ValueError, match="render_mode"):
        Renderer("ansi", env.config)


def test_pettingzoo_render_test() -> None:
    # Importing pettingzoo.test imports pettingzoo.classic through PettingZoo's deprecated
    # creation API, which warns at import time; only that warning, only for the import.
    with warnings.catch_warnings():
        warnings.filterwarnings(
            "ignore", message=r".*old environment creation API.*", category=DeprecationWarning
        )
        from pettingzoo.test import render_test

    render_test(lambda **kw: ost_v0.env(**SMALL, **kw))


def test_record_episode_writes_a_gif(tmp_path: Path) -> None:
    path = tmp_path / "episode.gif"

    def factory(**kw: Any) -> Any:
        return ost_v0.parallel_env(**SMALL, **kw)

    record = record_episode(factory, path, seed=0, every=10)
    assert record["ticks"] <= SMALL["max_cycles"]
    assert record["n_objects"] == 2
    with Image.open(path) as gif:
        assert gif.format == "GIF"
        assert gif.n_frames > 1
        assert gif.n_frames <= record["ticks"] // 10 + 2
    assert sorted(p.name for p in tmp_path.iterdir()) == ["episode.gif"]


def test_record_episode_thins_frames_and_leaves_a_given_env_open(tmp_path: Path) -> None:
    env = ost_v0.parallel_env(render_mode="rgb_array", **SMALL)
    path = tmp_path / "short.gif"
    record = record_episode(env, path, seed=1, every=1, max_frames=12)
    with Image.open(path) as gif:
        assert 2 <= gif.n_frames <= 12
    assert record["ticks"] == env.tick
    env.reset(seed=1)  # still usable
    assert env.render() is not None
    env.close()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["short.gif"]


def test_save_frame_writes_a_png(tmp_path: Path) -> None:
    env = ost_v0.parallel_env(**SMALL)  # no render mode: a throw-away renderer draws it
    env.reset(seed=0)
    run_to(env, 20)
    path = save_frame(env, tmp_path / "frame.png")
    with Image.open(path) as png:
        assert png.format == "PNG" and png.mode == "RGB"
        assert png.size[0] > png.size[1] > 0
    assert sorted(p.name for p in tmp_path.iterdir()) == ["frame.png"]


def test_failed_write_leaves_no_temp_file_and_keeps_the_old_file(tmp_path: Path) -> None:
    from ost_env.gif import _atomic

    target = tmp_path / "frame.png"
    target.write_bytes(b"old")

    def broken(f: Any) -> None:
        f.write(b"half a file")
        raise RuntimeError("disk full")

    with pytest.raises(RuntimeError, match="disk full"):
        _atomic(target, broken)
    assert target.read_bytes() == b"old"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["frame.png"]
    env = ost_v0.parallel_env(**SMALL)
    with pytest.raises(ValueError, match="every"):
        record_episode(env, tmp_path / "x.gif", every=0)
