"""Playing a checkpoint written by ``train.ppo_module``: the evaluation runner's loader hook.

A checkpoint is ``model.zip`` with ``model.zip.sha256`` beside it and the run's ``result.json``
(which names the algorithm and the learned module). :func:`load_policy` verifies the sha256
(through ``train.ppo_module.load_checkpoint``: a torn or altered file is a ValueError), checks
that the model's observation space is the env's, and answers each step's pending decisions with
the model's deterministic, masked choice, one batch for every robot (the model was trained with
parameter sharing). torch and SB3 are imported only here, only when a checkpoint is played.
"""

from __future__ import annotations

import json
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from baselines.controllers import Policy

ALGORITHMS = ("MaskablePPO", "PPO")


@dataclass(frozen=True)
class CheckpointInfo:
    algorithm: str
    module: str
    decision_options: int


def checkpoint_info(path: str | Path) -> CheckpointInfo:
    """What ``result.json`` beside the checkpoint says; ValueError naming the missing piece."""
    p = Path(path)
    if not p.is_file():
        raise ValueError(f"checkpoint {str(p)!r}: no such file")
    if not Path(f"{p}.sha256").is_file():
        raise ValueError(f"checkpoint {str(p)!r}: no {p.name}.sha256 beside it")
    result = p.parent / "result.json"
    try:
        data = json.loads(result.read_text(encoding="utf-8"))
        algorithm = str(data["algorithm"])
        module = str(data["args"]["module"])
        k = int(data["args"].get("decision_options", 4))
    except (OSError, ValueError, KeyError, TypeError) as exc:
        raise ValueError(
            f"checkpoint {str(p)!r}: {result} must be the result.json that train.ppo_module "
            f"wrote beside it (with 'algorithm' and 'args.module'): {exc}"
        ) from None
    if algorithm not in ALGORITHMS:
        raise ValueError(
            f"checkpoint {str(p)!r}: algorithm {algorithm!r} is not one of {ALGORITHMS}"
        )
    return CheckpointInfo(algorithm, module, k)


def load_policy(path: str | Path) -> Policy:
    """The checkpoint's policy (sha256 verified now; its spaces checked on the first step)."""
    import numpy as np
    import torch
    from sb3_contrib import MaskablePPO
    from stable_baselines3 import PPO

    from train.ppo_module import act, load_checkpoint

    torch.set_num_threads(1)  # small policies on a shared machine: one thread is fastest
    info = checkpoint_info(path)
    algorithm = MaskablePPO if info.algorithm == "MaskablePPO" else PPO
    model = load_checkpoint(path, algorithm)
    checked: list[bool] = []

    def policy(env: Any, observations: Mapping[str, Any]) -> dict[str, Any]:
        if not checked:
            space = env.observation_space(env.possible_agents[0])
            if space != model.observation_space:
                raise ValueError(
                    f"checkpoint {path}: its observation space {model.observation_space} is not "
                    f"this scene's {space} (trained on another number of robots, objects or "
                    f"learned modules)"
                )
            checked.append(True)
        chosen = act(env, dict(observations), model)
        pending = env.pending()
        # robots with nothing pending get the no-op whatever the model says
        return {a: chosen[a] if a in pending else _noop(chosen[a], np) for a in env.agents}

    return policy


def _noop(action: Any, np: Any) -> Any:
    if isinstance(action, int):
        return 0
    return np.zeros(2, dtype=np.float64)
