"""A verifier counterexample's scene played in the real env, and recorded as a GIF.

``protocols verify`` reports a scene (which subarea holds each object, and its n_i) and the
shortest trace in its abstract world, whose header names the robot that finds each object
(``finders``). ``scene_objects`` places those objects in the env: each beside the start of the
robot that finds it (several beside one robot side by side), so that robot finds it first, as
in the trace; ``replay`` plays the script on that scene with the
scripted deciders and writes the episode as a GIF. Given the trace's
:class:`~ost_env.message_schedule.MessageSchedule`, the env's channel also holds each message
back until its receiver has come as far as the trace has it when that message reaches it (a
late reply arrives late). The env's travel and sensing keep their own timing, so the episode
realises the counterexample's scene, start and message order, not its every interleaving; the
env's record (completed or not, the states at the end, messages still held) says whether the
defect shows there too.
"""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence
from typing import Any

from ost_env.config import OSTConfig
from ost_env.env import OSTParallelEnv
from ost_env.gif import record_episode
from ost_env.message_schedule import MessageSchedule
from ost_env.world.generator import ObjectSpec, robot_starts
from ost_env.world.layout import partition


def scene_objects(n_robots: int, finders: Sequence[int], needs: Sequence[int]) -> list[ObjectSpec]:
    """The objects of a verifier scene as env object specs (see the module docstring)."""
    if len(finders) != len(needs):
        raise ValueError(f"finders and needs differ in length: {len(finders)} and {len(needs)}")
    for h in finders:
        if isinstance(h, bool) or not isinstance(h, int) or not 0 <= h < n_robots:
            raise ValueError(f"each finder must be a robot 0..{n_robots - 1}, got {h!r}")
    params = OSTConfig(n_robots=n_robots, n_max=max(needs, default=1)).physics
    starts = robot_starts(params, partition(n_robots, params.area_width, params.area_height))
    out = []
    placed = [0] * n_robots
    for h, n in zip(finders, needs, strict=True):
        x, y = (float(v) for v in starts[h])
        k = placed[h]
        placed[h] += 1
        # beside the start, the k-th one a little further along the sweep; destination at the top
        spot = (x + 1.0 + 1.6 * k, y + 0.6)
        out.append(ObjectSpec(spot, (spot[0], params.area_height - 1.0), int(n)))
    return out


def replay(
    script: str,
    n_robots: int,
    finders: Sequence[int],
    needs: Sequence[int],
    gif: str | os.PathLike[str],
    max_cycles: int = 3000,
    every: int = 20,
    schedule: MessageSchedule | None = None,
    timing: Mapping[str, int] | None = None,
) -> dict[str, Any]:
    """Play ``script`` on the scene (with ``schedule``'s message order, if given) and write the
    GIF; returns the env's episode record with the robots' states at the end under
    ``"final_states"`` and the message copies still held back under ``"held_messages"``.
    ``timing``: the env's ``latency``, ``wait_timeout`` and ``blocked_timeout`` (any of them;
    the defaults otherwise), as a timed counterexample was found with."""
    objects = scene_objects(n_robots, finders, needs)
    env = OSTParallelEnv(
        script=script,
        n_robots=n_robots,
        objects=objects,
        max_cycles=max_cycles,
        render_mode="rgb_array",
        record_trace=schedule is not None,
        **dict(timing or {}),
    )
    try:
        on_reset = None if schedule is None else schedule.attach
        record = record_episode(env, gif, seed=0, every=every, on_reset=on_reset)
        record["final_states"] = [a.state.name for a in env.robots]
        record["held_messages"] = len(env.channel.held)
    finally:
        env.close()
    return record
