"""Recording episodes as animated GIFs and single frames as PNGs.

:func:`record_episode` plays one episode (no-op actions, or a policy's), keeps every
``every``-th frame (and the last), and writes them as a looping GIF; :func:`save_frame` writes
the current frame of an env as a PNG. Both write to a temporary file in the target's directory
and move it into place with ``os.replace``, so a reader never sees half a file.

Frames share one palette, taken from the first frame (its legend shows every state and message
colour), so the GIF does not flicker and PIL can store each frame as the box that changed.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray
from pettingzoo import ParallelEnv
from PIL import Image

from ost_env.atomic import write_with
from ost_env.render import Renderer

__all__ = ["record_episode", "save_frame"]

EnvFactory = Callable[..., ParallelEnv[Any, Any, Any]]
Policy = Callable[[Any, Mapping[str, Any]], dict[str, Any]]
"""The actions for a step, from the env and the observations of the last step (or reset)."""


def record_episode(
    env: ParallelEnv[Any, Any, Any] | EnvFactory,
    path: str | os.PathLike[str],
    seed: int | None = 0,
    every: int = 10,
    max_frames: int = 400,
    fps: float = 10.0,
    width: int | None = None,
    hold_last: float = 2.0,
    policy: Policy | None = None,
    on_reset: Callable[[Any], object] | None = None,
) -> dict[str, Any]:
    """Play one episode and write it to ``path`` as an animated GIF: with no-op actions (every
    module scripted), or the actions ``policy(env, observations)`` returns each step (a learned
    module's, e.g. ``baselines.checkpoint.load_policy``).

    ``env`` is an OST parallel env, or a factory called as ``env(render_mode="rgb_array")``
    (a factory's env is closed afterwards; a given env is left open). Frames are drawn at tick 0,
    every ``every`` ticks and at the last tick; when more than ``max_frames`` would be kept, every
    other one is dropped and ``every`` doubles, so the GIF always spans the whole episode. Frames
    wider than ``width`` pixels are scaled down. Each frame shows ``1 / fps`` seconds, the last
    one ``hold_last`` seconds. ``on_reset(env)`` is called after the reset, before the first
    step (to attach a :class:`~ost_env.message_schedule.MessageSchedule` or a
    :class:`~ost_env.model_trace.ModelTrace`). Returns the episode record
    (``game.episode_record()``).
    """
    if isinstance(every, bool) or not isinstance(every, int) or every < 1:
        raise ValueError(f"every must be an int >= 1, got {every!r}")
    if isinstance(max_frames, bool) or not isinstance(max_frames, int) or max_frames < 2:
        raise ValueError(f"max_frames must be an int >= 2, got {max_frames!r}")
    if not fps > 0:
        raise ValueError(f"fps must be > 0, got {fps!r}")
    owned = not isinstance(env, ParallelEnv)
    game: Any = env(render_mode="rgb_array") if owned else env
    renderer = Renderer("rgb_array", game.config)
    try:
        observations, _ = game.reset(seed=seed)
        if on_reset is not None:
            on_reset(game)
        palette: Image.Image | None = None
        frames: list[tuple[int, Image.Image]] = []

        def keep(last: bool = False) -> None:
            nonlocal palette, every
            if not last and len(frames) >= max_frames - 1:  # leave room for the last frame
                every *= 2
                frames[:] = [f for f in frames if f[0] % every == 0]
                if game.tick % every:
                    return
            image = _fit(_draw(renderer, game), width)
            if palette is None:
                palette = image.quantize(256, method=Image.Quantize.MEDIANCUT)
            frames.append((game.tick, image.quantize(palette=palette, dither=Image.Dither.NONE)))

        keep()
        record: dict[str, Any] = {}
        while game.agents:
            actions = {a: 0 for a in game.agents} if policy is None else policy(game, observations)
            observations, *_ = game.step(actions)
            renderer.observe(game)
            if not game.agents:
                record = game.episode_record()
                keep(last=True)
            elif game.tick % every == 0:
                keep()
    finally:
        renderer.close()
        if owned:
            game.close()
    images = [image for _, image in frames]
    step_ms = max(20, round(1000 / fps))
    durations = [step_ms] * (len(images) - 1) + [max(step_ms, round(1000 * hold_last))]
    _atomic(
        path,
        lambda f: images[0].save(
            f,
            format="GIF",
            save_all=True,
            append_images=images[1:],
            duration=durations,
            loop=0,
            optimize=False,
        ),
    )
    return record


def save_frame(env: ParallelEnv[Any, Any, Any], path: str | os.PathLike[str]) -> Path:
    """Write the env's current frame to ``path`` as a PNG; returns the path.

    An env made with render_mode "rgb_array" renders itself; any other env is drawn by a
    throw-away :class:`~ost_env.render.Renderer`.
    """
    game: Any = env
    if game.render_mode == "rgb_array":
        frame = game.render()
    else:
        renderer = Renderer("rgb_array", game.config)
        try:
            frame = _draw(renderer, game)
        finally:
            renderer.close()
    image = Image.fromarray(frame, "RGB")
    _atomic(path, lambda f: image.save(f, format="PNG", optimize=True))
    return Path(path)


def _draw(renderer: Renderer, env: Any) -> NDArray[np.uint8]:
    frame = renderer.draw(env)
    assert frame is not None
    return frame


def _fit(frame: NDArray[np.uint8], width: int | None) -> Image.Image:
    image = Image.fromarray(frame, "RGB")
    if width is not None and image.width > width:
        height = max(1, round(image.height * width / image.width))
        image = image.resize((width, height), Image.Resampling.LANCZOS)
    return image


def _atomic(path: str | os.PathLike[str], write: Callable[[Any], None]) -> None:
    """Run ``write`` on a temporary file beside ``path``, then move it onto ``path``."""
    write_with(path, write)
