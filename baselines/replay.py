"""What an episode file must hold to replay its episode, and the replay itself.

:func:`replay_info` gives the seed, the full configuration (``OSTConfig.to_dict()``), the script
with the sha256 of its file and of every file it includes, and the versions of Python and of the
packages that decide a trajectory. :func:`replay` rebuilds the env from such a dict, refusing a
script whose files changed since, and plays the episode again with every module scripted.
"""

from __future__ import annotations

import hashlib
import platform
from collections.abc import Mapping
from importlib import metadata
from typing import Any

from ost_env import OSTConfig, ost_v0
from protocols.loader import script_files

__all__ = ["VERSIONED", "replay", "replay_info", "script_hashes"]

VERSIONED = ("ost-env", "numpy", "pymunk", "pettingzoo", "gymnasium", "lark")
"""The packages whose versions an episode file records: the env and what shapes its steps."""


def script_hashes(script: str) -> dict[str, str]:
    """File name -> sha256 of a script's file and of each file it includes, the script's own
    first."""
    return {p.name: hashlib.sha256(p.read_bytes()).hexdigest() for p in script_files(script)}


def replay_info(env: Any) -> dict[str, Any]:
    """The seed, config, script and versions of ``env``'s current episode (after reset)."""
    if env.seed_used is None:
        raise RuntimeError("call reset() before replay_info(): there is no episode yet")
    config: OSTConfig = env.config
    return {
        "seed": env.seed_used,
        "config": config.to_dict(),
        "script": {"name": env.script.name, "files": script_hashes(config.script)},
        "versions": {"python": platform.python_version()}
        | {name: metadata.version(name) for name in VERSIONED},
    }


def replay(info: Mapping[str, Any]) -> dict[str, Any]:
    """Play the episode ``info`` (from :func:`replay_info`) again, every module scripted, and
    return its record. ValueError if the script's files are not the ones recorded."""
    config = dict(info["config"])
    now = script_hashes(config["script"])
    if now != info["script"]["files"]:
        changed = sorted(k for k in now.keys() | info["script"]["files"].keys()
                         if now.get(k) != info["script"]["files"].get(k))  # fmt: skip
        raise ValueError(
            f"the script {config['script']!r} is not the one recorded: {', '.join(changed)} "
            f"changed (sha256 differs); the episode would not replay"
        )
    config.pop("render_mode", None)
    env = ost_v0.parallel_env(**config)
    env.reset(seed=info["seed"])
    while env.agents:
        env.step({a: 0 for a in env.agents})
    return dict(env.episode_record())
